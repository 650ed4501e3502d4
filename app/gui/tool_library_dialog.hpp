// Fresa — the tool library editor (Toolpaths workspace): every cutter's geometry, holder and
// cutting data per material, with the feed each gives; saved only when the library's own
// loader accepts it (machine::saveToolLibrary), so an edit can never leave a library the
// CLI or the next session would refuse.
// SPDX-License-Identifier: GPL-3.0-or-later
#pragma once

#include "fresa/machine/tool_library.hpp"

#include <QDialog>
#include <QString>

#include <filesystem>

class QComboBox;
class QDoubleSpinBox;
class QLabel;
class QLineEdit;
class QListWidget;
class QSpinBox;
class QTableWidget;

namespace fresa::app {

class ToolLibraryDialog final : public QDialog {
    Q_OBJECT
public:
    /// Edits a copy of `library`; Save writes it to `target` (the user's library).
    ToolLibraryDialog(machine::ToolLibrary library, std::filesystem::path target, QWidget* parent = nullptr);

    /// The library as edited so far (the form's values included).
    const machine::ToolLibrary& library();
    /// Checks and writes the library to the target (atomically; nothing is written when the
    /// loader would refuse it). Returns "" or the error, which also shows in the dialog.
    QString save();
    int toolCount() const;
    /// Shows tool `row` (0-based, in library order) in the form; false when out of range.
    bool selectTool(int row);
    int selectedTool() const { return current_; }
    /// Adds a copy of the selected tool with the next free id (selected afterwards).
    void addTool();
    /// Removes the selected tool (a library keeps at least one).
    void removeTool();
    const std::filesystem::path& target() const { return target_; }

private:
    void showTool(int row);
    void storeTool();   ///< form -> library_.tools[current_]
    void updateFeeds();
    void updateList();

    machine::ToolLibrary library_;
    std::filesystem::path target_;
    int current_ = -1;
    bool loading_ = false;  ///< showTool fills the form: no store
    QListWidget* list_;
    QSpinBox* id_;
    QLineEdit* name_;
    QComboBox* type_;
    QDoubleSpinBox *diameter_, *corner_, *flute_, *overall_, *stickout_, *shank_, *holderDiameter_, *holderLength_;
    QSpinBox* flutes_;
    QTableWidget* cutting_;  ///< rows: knownMaterials(); columns: use, rpm, chip load, stepdown, stepover, feed
    QLabel* error_;
};

} // namespace fresa::app
