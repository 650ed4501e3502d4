// Fresa app — one editor widget per declared parameter (core::ParamInfo), shared by the
// Plan and Toolpaths panels: the widget follows the type (Real -> QDoubleSpinBox with the
// unit as suffix and the declared range, Integer -> QSpinBox, Boolean -> QCheckBox,
// Text -> QLineEdit, Choice -> QComboBox), the tooltip gives the CLI flag, the help and
// the default, and values go in and out as the C-locale text the ParamTables parse.
// SPDX-License-Identifier: GPL-3.0-or-later
#pragma once

#include "fresa/core/params.hpp"

#include <QString>

#include <functional>
#include <map>
#include <string>
#include <vector>

class QFormLayout;
class QVBoxLayout;
class QWidget;

namespace fresa::app {

struct ParamEditor {
    core::ParamInfo info;
    QWidget* widget = nullptr;  ///< object name = the parameter's name
};

/// Creates the editor of `info` (parent `parent`) and adds it with its label as a row of
/// `rows`. The value is not set: call setParamEditorText (e.g. with info.defaultText).
ParamEditor addParamEditor(const core::ParamInfo& info, QWidget* parent, QFormLayout* rows);

/// Shows `text` (C locale). A real finer than the editor shows widens its decimals, so a
/// scripted value is used exactly. Throws core::UsageError when a number does not parse.
void setParamEditorText(const ParamEditor& editor, const std::string& text);

/// The editor's value as C-locale text.
std::string paramEditorText(const ParamEditor& editor);

/// One value change of a parameter (or of a panel's own choice, e.g. "machine"), as text.
struct ParamChange {
    std::string name;
    std::string before, after;
};
/// What one user gesture changed: one editor, or every editor a Reset moved.
using ParamEdited = std::function<void(const std::vector<ParamChange>& changes)>;

/// The editors of one panel, in declaration order, and what the panels do with all of them.
class ParamEditors {
public:
    /// Checks that `text` is a valid value of parameter `name` (throws core::UsageError
    /// naming the range otherwise), e.g. by setting it on a scratch parameter struct.
    using Check = std::function<void(const std::string& name, const std::string& text)>;

    /// addParamEditor, kept here.
    void add(const core::ParamInfo& info, QWidget* parent, QFormLayout* rows);
    /// One editor per parameter of `infos`, in order, in titled group boxes added to
    /// `layout` (children of `parent`): a new box whenever groupOf[name] changes; names it
    /// does not list go to "Other".
    void addGrouped(const std::vector<core::ParamInfo>& infos, const std::map<std::string, QString>& groupOf,
                    QWidget* parent, QVBoxLayout* layout);
    std::size_t size() const { return editors_.size(); }
    /// The editor widget of parameter `name`, nullptr when there is none.
    QWidget* widget(const std::string& name) const;
    /// name -> value text (C locale), every editor.
    std::map<std::string, std::string> values() const;
    /// Calls f(name, value text) for every editor in declaration order.
    void forEach(const std::function<void(const std::string&, const std::string&)>& f) const;
    /// Shows `text` in the editor of `name` after `check` accepted it; false when no
    /// editor has that name.
    bool set(const std::string& name, const std::string& text, const Check& check);
    /// Every editor back to its declared default (one ParamEdited call for all of them).
    void resetToDefaults();

    /// From now on, reports every change of an editor's value (typed, stepped, picked,
    /// set() and resetToDefaults()) to `onEdited`: the undo history's feed. Changes made by
    /// setQuietly are not reported. Call once, after the editors exist.
    void watch(ParamEdited onEdited);
    /// Shows `text` in the editor of `name` without reporting it (undo, redo, opening a
    /// project). False when no editor has that name; core::UsageError for a number that
    /// does not parse.
    bool setQuietly(const std::string& name, const std::string& text);

private:
    void changed(std::size_t index);

    std::vector<ParamEditor> editors_;
    std::vector<std::string> shown_;     ///< per editor: the value last reported (watch)
    ParamEdited onEdited_;
    bool quiet_ = false;                 ///< inside setQuietly
    std::vector<ParamChange>* batch_ = nullptr;  ///< inside resetToDefaults: collects
};

/// "grid-cell" -> "Grid cell".
QString parameterLabel(const std::string& name);

/// "deg" -> "°"; other units as they are.
QString displayUnit(const std::string& unit);

} // namespace fresa::app
