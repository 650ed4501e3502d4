// Fresa — the "Toolpaths" side panel: the job's parameters as editors generated from
// cam::jobParameterInfos() (job, roughing and finishing groups; one declaration gives the
// CLI flags and this panel), the machine profile and post (G-code dialect) choosers, the
// Make toolpaths / Reset / Export job folder buttons, and the result: the setup stepper
// (number, name, A angle, estimated time; the selected setup is the one the 3D view
// shows), the selected setup's operations (tool, speeds, stepover, path lengths, with the
// colour the view draws them in), the totals and the warnings.
// SPDX-License-Identifier: GPL-3.0-or-later
#pragma once

#include "gui/param_editors.hpp"

#include "fresa/cam/job.hpp"
#include "fresa/core/params.hpp"
#include "fresa/gcode/post.hpp"

#include <QWidget>

#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <vector>

class QComboBox;
class QLabel;
class QListWidget;
class QPushButton;
class QToolButton;
class QTreeWidget;

namespace fresa::app {

struct JobOutcome;

class JobPanel final : public QWidget {
    Q_OBJECT
public:
    /// Lists the machine profiles of `resources`/machines (machine::listProfiles); the
    /// default profile is "stepcraft-2840-4th-axis" when present (as `fresa job`), else the
    /// first. An empty `resources` or one without profiles leaves the chooser empty and
    /// says so (Make toolpaths then fails with that message).
    explicit JobPanel(const std::filesystem::path& resources, QWidget* parent = nullptr);

    /// One editor per parameter of cam::jobParameterInfos(), in its order, by type:
    /// Real -> QDoubleSpinBox (unit as suffix, declared range, enough decimals for the
    /// default and the minimum), Integer -> QSpinBox, Boolean -> QCheckBox, Text ->
    /// QLineEdit, Choice -> QComboBox. objectName = the flag name, tooltip = the help.
    QWidget* editor(const std::string& name) const;
    const std::vector<core::ParamInfo>& infos() const { return infos_; }
    std::size_t editorCount() const { return editors_.size(); }

    /// The editors' values as text, by flag name (the form cam::setJobParameter takes).
    std::map<std::string, std::string> values() const;
    /// The parameters as shown. Throws core::UsageError when an editor holds a value the
    /// job rejects (only a text field can).
    cam::JobParams params() const;
    /// Sets the editor of `name` from text after cam::setJobParameter accepted it. Returns
    /// false for an unknown name; throws core::UsageError for a bad value (nothing changes).
    bool setValue(const std::string& name, const std::string& text);
    /// Every editor back to the declared default (ParamInfo::defaultText).
    void resetToDefaults();
    /// Reports the user's changes of the parameters, of the machine (name "machine", the
    /// profile name) and of the post (name "post", a dialect name or "" for the machine's
    /// default): the undo history.
    void watch(ParamEdited onEdited);
    /// setValue, setMachine or setPost (by the names above) without reporting the change.
    /// False for an unknown name or machine; core::UsageError for a bad value.
    bool setQuietly(const std::string& name, const std::string& text);

    /// The chosen machine profile name ("" when there is none).
    std::string machineName() const;
    /// Selects a listed profile; false when `name` is not listed.
    bool setMachine(const std::string& name);
    /// The chosen post: nullopt for the machine profile's own ("machine default").
    std::optional<gcode::Dialect> post() const;
    /// "" (the machine's default) or a gcode::dialectName; throws core::UsageError otherwise.
    void setPost(const std::string& name);
    const std::filesystem::path& resources() const { return resources_; }
    /// The tool library the toolpaths use: the user's (userToolLibrary()) once it exists,
    /// else the shipped resources/tools/tools.json.
    std::filesystem::path toolLibraryPath() const;
    /// Where the tool library editor saves: <config>/Fresa/tools.json (QStandardPaths).
    static std::filesystem::path userToolLibrary();
    /// Opens the tool library editor on the current library (modal). True when saved.
    bool editToolLibrary();

    /// Enables Make toolpaths (a model is open, nothing runs) and Export (a job is shown,
    /// nothing runs). `planning`: the plan that the toolpaths need runs first.
    void setState(bool hasModel, bool planning, bool running, bool hasJob);
    /// Fills the stepper, totals and warnings of `outcome` and selects setup 0.
    void showOutcome(const JobOutcome& outcome);
    /// No result (a new model or plan).
    void clearOutcome();

    /// Number of setups listed and the selected one (-1: none).
    int setupCount() const;
    int selectedSetup() const;
    /// Selects setup `index` (0-based) in the stepper, which emits setupSelected. False
    /// when out of range.
    bool selectSetup(int index);

Q_SIGNALS:
    void jobRequested();
    void exportRequested();
    /// The stepper's selection changed (0-based setup index).
    void setupSelected(int index);

private:
    void showOperations(int setup);
    void updateToolLibraryLabel();

    std::filesystem::path resources_;
    QLabel* toolLibrary_ = nullptr;
    ParamEdited onEdited_;
    std::string shownMachine_, shownPost_;  ///< last reported (watch)
    bool quiet_ = false;
    std::vector<core::ParamInfo> infos_;
    ParamEditors editors_;
    QComboBox* machine_;
    QComboBox* post_;
    QPushButton* runButton_;
    QPushButton* resetButton_;
    QPushButton* exportButton_;
    QToolButton* previous_;
    QToolButton* next_;
    QLabel* summary_;
    QTreeWidget* setups_;
    QTreeWidget* operations_;
    QListWidget* warnings_;
    const JobOutcome* outcome_ = nullptr;  ///< the outcome shown (owned by the window), or null
};

} // namespace fresa::app
