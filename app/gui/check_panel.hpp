// Fresa — the "Mesh check" side panel: the CheckReport as a tree with colour-coded
// status, the units choice when the file does not declare its units, plus the legend of the
// highlighting colours used in the 3D view.
// SPDX-License-Identifier: GPL-3.0-or-later
#pragma once

#include "fresa/core/check.hpp"

#include <QWidget>

class QComboBox;
class QLabel;
class QTreeWidget;

namespace fresa::app {

class CheckPanel final : public QWidget {
    Q_OBJECT
public:
    explicit CheckPanel(QWidget* parent = nullptr);

    /// Shows `report` of the model `name`; `seconds` is the load + check time.
    void setReport(const QString& name, const core::CheckReport& report, double seconds);
    void clear();

    /// The units choice ("Choose units when the file has none"): shown when the report's
    /// units are not declared by the file (a guess, or unknown), or once the user chose
    /// one for this model. Offers mm, cm, m and inch; shows mm (as read) until the user
    /// picks. The choice is kept across setReport calls for the same `name` (the window
    /// re-checks the rescaled model) and forgotten for another name, by clear() and by
    /// resetUnitsChoice().
    core::Unit chosenUnit() const { return chosen_; }
    /// Picks `unit` (Millimetre, Centimetre, Metre or Inch) as if the user had; emits
    /// unitsChosen when it differs from the current choice. False for another unit.
    bool chooseUnit(core::Unit unit);
    void resetUnitsChoice();
    bool unitsChoiceVisible() const;

Q_SIGNALS:
    /// The user chose the file's unit: `fileToMillimetres` = core::unitToMillimetres(unit),
    /// the factor from the file's numbers (as read, i.e. taken as mm) to millimetres,
    /// absolute (not relative to an earlier choice): the window rescales the mesh as read.
    void unitsChosen(double fileToMillimetres, fresa::core::Unit unit);

private:
    void showUnitsChoice(const core::CheckReport& report);
    QLabel* title_;
    QLabel* verdict_;
    QTreeWidget* tree_;
    QLabel* legend_;
    QWidget* unitsRow_;
    QComboBox* unitsBox_;
    QLabel* unitsHint_;
    core::Unit chosen_ = core::Unit::Unknown;  ///< Unknown: no choice made
    QString reportName_;
    bool settingUnits_ = false;
};

} // namespace fresa::app
