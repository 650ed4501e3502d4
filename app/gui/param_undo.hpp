// Fresa — undo and redo of parameter changes: one QUndoCommand per user gesture on a panel
// (an edited value, a picked machine, a Reset), merged while the same value is being typed or
// stepped, so that Ctrl+Z goes back one decision, not one keystroke.
// SPDX-License-Identifier: GPL-3.0-or-later
#pragma once

#include "gui/param_editors.hpp"

#include <QString>
#include <QUndoCommand>

#include <chrono>
#include <functional>
#include <string>
#include <vector>

namespace fresa::app {

class ParamEditCommand final : public QUndoCommand {
public:
    /// Shows a value in the panel without reporting it (PlanPanel/JobPanel::setQuietly).
    using Apply = std::function<void(const std::string& name, const std::string& text)>;

    /// `changes` are already on screen (the first redo does nothing). `panel` names the
    /// panel in the command's text ("Plan"); `panelId` (> 0) keeps panels' commands apart
    /// for merging.
    ParamEditCommand(const QString& panel, int panelId, Apply apply, std::vector<ParamChange> changes);

    void undo() override;
    void redo() override;
    int id() const override { return panelId_; }
    /// Merges a later change of the same single value made within mergeWindow of the last
    /// one (typing 1, 12, 12.5 is one step) into this command.
    bool mergeWith(const QUndoCommand* other) override;

    const std::vector<ParamChange>& changes() const { return changes_; }
    static constexpr std::chrono::milliseconds mergeWindow{1500};

private:
    void updateText();

    QString panel_;
    int panelId_;
    Apply apply_;
    std::vector<ParamChange> changes_;
    bool applied_ = true;  ///< the changes are on screen (redo skips the first time)
    std::chrono::steady_clock::time_point last_;
};

} // namespace fresa::app
