// Fresa — the "Plan" side panel: the planner's parameters as editors generated from
// cam::planParameterInfos() (one declaration gives the CLI flags, this panel and the
// project file), the Plan and Reset buttons, and the result: the chart legend (colour,
// top/bottom or A angle, area, faces), the area no cutter sees, the warnings, and the
// Segmentation / Saliency view switch.
// SPDX-License-Identifier: GPL-3.0-or-later
#pragma once

#include "gui/param_editors.hpp"

#include "fresa/cam/plan.hpp"
#include "fresa/core/params.hpp"

#include <QWidget>

#include <string>
#include <vector>

class QButtonGroup;
class QLabel;
class QPushButton;
class QRadioButton;
class QScrollArea;
class QTreeWidget;

namespace fresa::app {

struct PlanOutcome;

class PlanPanel final : public QWidget {
    Q_OBJECT
public:
    explicit PlanPanel(QWidget* parent = nullptr);

    /// One editor per parameter, in pipeline order, by type: Real -> QDoubleSpinBox (unit
    /// as suffix, declared range, enough decimals for the default and the minimum),
    /// Integer -> QSpinBox, Boolean -> QCheckBox, Text -> QLineEdit, Choice -> QComboBox.
    /// Each editor's objectName is the parameter's flag name and its tooltip the help.
    QWidget* editor(const std::string& name) const;
    const std::vector<core::ParamInfo>& infos() const { return infos_; }
    std::size_t editorCount() const { return editors_.size(); }

    /// The editors' values as text, by flag name (the form cam::setPlanParameter takes).
    std::map<std::string, std::string> values() const;
    /// The parameters as shown. Throws core::UsageError when an editor holds a value the
    /// planner rejects (only a text field can).
    cam::PlanParams params() const;
    /// Sets the editor of `name` from text, after cam::setPlanParameter accepted it.
    /// Returns false for an unknown name; throws core::UsageError for a bad value.
    bool setValue(const std::string& name, const std::string& text);
    /// Every editor back to the declared default (ParamInfo::defaultText).
    void resetToDefaults();
    /// Reports the user's parameter changes (ParamEditors::watch): the undo history.
    void watch(ParamEdited onEdited) { editors_.watch(std::move(onEdited)); }
    /// setValue without reporting the change (undo, redo, opening a project).
    bool setQuietly(const std::string& name, const std::string& text);

    /// Enables the Plan button (a model is open and no plan is running).
    void setState(bool hasModel, bool running);
    /// Shows the legend, summary and warnings of `outcome`.
    void showOutcome(const PlanOutcome& outcome);
    /// No result (a new model was opened).
    void clearOutcome();
    bool saliencyView() const;

Q_SIGNALS:
    void planRequested();
    /// The user picked the Segmentation (false) or Saliency (true) colouring.
    void colouringChanged(bool saliency);

private:

    std::vector<core::ParamInfo> infos_;
    ParamEditors editors_;
    QPushButton* planButton_;
    QPushButton* resetButton_;
    QRadioButton* segmentationView_;
    QRadioButton* saliencyView_;
    QLabel* summary_;
    QTreeWidget* legend_;
    QLabel* warnings_;
    QScrollArea* warningsArea_ = nullptr;
};

} // namespace fresa::app
