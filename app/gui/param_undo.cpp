// SPDX-License-Identifier: GPL-3.0-or-later
#include "gui/param_undo.hpp"

#include <QObject>

namespace fresa::app {

ParamEditCommand::ParamEditCommand(const QString& panel, int panelId, Apply apply, std::vector<ParamChange> changes)
    : panel_(panel), panelId_(panelId), apply_(std::move(apply)), changes_(std::move(changes)),
      last_(std::chrono::steady_clock::now())
{
    updateText();
}

void ParamEditCommand::updateText()
{
    if (changes_.size() == 1) {
        const ParamChange& c = changes_.front();
        setText(QObject::tr("%1: %2 %3 → %4")
                    .arg(panel_, parameterLabel(c.name), QString::fromStdString(c.before), QString::fromStdString(c.after)));
    } else {
        setText(QObject::tr("%1: %n parameter(s) reset", nullptr, static_cast<int>(changes_.size())).arg(panel_));
    }
}

void ParamEditCommand::undo()
{
    // Last change first: a list may name a value twice only through merging, which keeps one.
    for (auto it = changes_.rbegin(); it != changes_.rend(); ++it) apply_(it->name, it->before);
    applied_ = false;
}

void ParamEditCommand::redo()
{
    if (applied_) return;  // pushed: already on screen
    for (const ParamChange& c : changes_) apply_(c.name, c.after);
    applied_ = true;
}

bool ParamEditCommand::mergeWith(const QUndoCommand* other)
{
    const auto* next = dynamic_cast<const ParamEditCommand*>(other);
    if (next == nullptr || next->panelId_ != panelId_) return false;
    if (changes_.size() != 1 || next->changes_.size() != 1) return false;
    if (changes_.front().name != next->changes_.front().name) return false;
    if (next->last_ - last_ > mergeWindow) return false;
    changes_.front().after = next->changes_.front().after;
    last_ = next->last_;
    updateText();
    // Typed back to where it started: the command is a no-op (QUndoStack drops it).
    if (changes_.front().after == changes_.front().before) setObsolete(true);
    return true;
}

} // namespace fresa::app
