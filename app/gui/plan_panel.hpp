// Fresa — the "Plan" side panel: the planner's parameters as editors generated from
// cam::planParameterInfos() (one declaration gives the CLI flags, this panel and the
// project file), the Plan and Reset buttons, and the result: the chart legend (colour,
// top/bottom or A angle, area, faces), the area no cutter sees, the warnings, and the
// Segmentation / Saliency view switch. Besides the declared parameters it holds the two
// inputs `fresa plan` takes as flags: the rotation axis set by hand (`axis`, x,y,z in the
// model's frame, with Search/X/Y/Z buttons; empty = the search) and the per-face saliency
// file (`saliency-file`, written by the saliency brush; empty = computed), and the
// saliency brush's controls (seed A.3.3, Fig. A.6d).
// SPDX-License-Identifier: GPL-3.0-or-later
#pragma once

#include "gui/model_setup_stock.hpp"
#include "gui/param_editors.hpp"

#include "fresa/cam/plan.hpp"
#include "fresa/core/params.hpp"

#include <QWidget>

#include <filesystem>
#include <optional>
#include <span>
#include <string>
#include <vector>

class QAbstractButton;
class QButtonGroup;
class QCheckBox;
class QDoubleSpinBox;
class QGroupBox;
class QLabel;
class QLineEdit;
class QPushButton;
class QRadioButton;
class QScrollArea;
class QListWidget;
class QTreeWidget;

namespace fresa::app {

struct SetupSequenceOutcome;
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

    /// The editors' values as text, by flag name (the form cam::setPlanParameter takes),
    /// plus "axis" and "saliency-file" when they are set (not empty): so the defaults give
    /// exactly cam::planParameterValues(PlanParams{}), and a project stores both inputs.
    std::map<std::string, std::string> values() const;
    /// The parameters as shown, with userAxis from `axis` and saliencyFile from
    /// `saliency-file`. Throws core::UsageError when an editor holds a value the planner
    /// rejects (only a text field can).
    cam::PlanParams params() const;
    /// Sets the editor of `name` from text, after cam::setPlanParameter accepted it (for
    /// "axis": parsePlanAxis; "saliency-file": any path, "" = none). Returns false for an
    /// unknown name; throws core::UsageError for a bad value.
    bool setValue(const std::string& name, const std::string& text);
    /// Every editor back to the declared default (ParamInfo::defaultText); the axis back to
    /// the search and no saliency file. One report (watch) for all of them.
    void resetToDefaults();
    /// Reports the user's parameter changes (ParamEditors::watch, and the axis and
    /// saliency-file fields): the undo history.
    void watch(ParamEdited onEdited);
    /// setValue without reporting the change (undo, redo, opening a project).
    bool setQuietly(const std::string& name, const std::string& text);

    /// Enables the Plan button (a model is open and no plan is running).
    void setState(bool hasModel, bool running);
    /// Shows the legend, summary and warnings of `outcome`.
    void showOutcome(const PlanOutcome& outcome);
    /// No result (a new model was opened).
    void clearOutcome();

    // --- The fabrication sequence (seed A.3.5) ------------------------------------------
    /// The setups of the plan on screen: row 0 is the model, rows 1..n the setups in milling
    /// order (number, name, A angle, stock and target volumes). Selecting a row emits
    /// setupPreviewSelected(row - 1) (-1: the model).
    void showFabrication(const SetupSequenceOutcome& outcome);
    /// No setups (a new plan, or a run that failed or was cancelled; `message` says why).
    void clearFabrication(const QString& message = {});
    /// While the sequence is computed the button is disabled.
    void setFabricationRunning(bool running);
    int setupCount() const;
    /// Selects setup `index` (0-based; -1 the model) as a click does. False when out of range.
    bool selectSetup(int index);
    bool saliencyView() const;

    // --- Rotation axis by hand --------------------------------------------------------
    /// The axis set by hand (unit), none for the search. Throws core::UsageError when the
    /// field holds text that is not an axis.
    std::optional<core::Vec3> userAxis() const;
    /// The `axis` field's text ("" = search; "1,0,0" after the X button).
    std::string axisText() const;

    // --- The stock preview of the Model workspace ---------------------------------------
    /// stock-diameter, stock-length, model-height and the axis (none while the field does
    /// not parse) as shown.
    StockPreview stockPreview() const;

    // --- The saliency brush ---------------------------------------------------------------
    bool brushActive() const;
    double brushRadius() const;  ///< mm (default 3, 0.1 .. 100)
    bool brushErasing() const;
    /// Shows how many of the faces are painted (the view's SaliencyBrush::paintedCount);
    /// Apply is enabled while some are.
    void setBrushPainted(std::size_t painted, std::size_t faces);
    /// Writes `values` (one per face of the plan's segmentation mesh, each in [0, 1]) with
    /// writeBrushSaliency (a new file in the temporary folder, or in `dir`), sets
    /// `saliency-file` to it (reported to watch, like a user edit) and emits planRequested.
    /// Returns the file, or an empty path when writing failed (the message is shown in the
    /// panel and returned by brushError()).
    std::filesystem::path applySaliency(std::span<const double> values, const std::filesystem::path& dir = {});
    QString brushError() const { return brushError_; }

    /// Parses an axis "x,y,z" (three C-locale numbers, not all zero) into a unit vector.
    /// Throws core::UsageError naming the text otherwise.
    static core::Vec3 parsePlanAxis(const std::string& text);

Q_SIGNALS:
    void planRequested();
    /// "Compute setups": the fabrication sequence of the plan on screen.
    void fabricationRequested();
    /// A setup (0-based) or the model (-1) was chosen in the setup list.
    void setupPreviewSelected(int index);
    /// The user picked the Segmentation (false) or Saliency (true) colouring.
    void colouringChanged(bool saliency);
    /// stock-diameter, stock-length, model-height or the axis changed (however: typed,
    /// undo, a project, Reset): read stockPreview(). Separate from watch().
    void stockPreviewChanged();
    /// The brush was switched on or off (on also switches to the Saliency view).
    void brushToggled(bool on);
    void brushRadiusChanged(double radiusMm);
    void brushEraseToggled(bool erasing);
    /// "Apply": the window passes the view's brush values to applySaliency().
    void brushApplyRequested();
    /// "Clear": the window clears the view's brush (SaliencyBrush::clear).
    void brushClearRequested();

private:
    void buildAxisBox(QGroupBox* box);
    void buildBrushBox(QGroupBox* box);
    /// Shows `text` in the axis field and the matching button; reports through watch
    /// unless quiet.
    void showAxis(const std::string& text, bool report);
    void showSaliencyFile(const std::string& text, bool report);
    void report(const std::vector<ParamChange>& changes);

    ParamEdited onEdited_;
    std::vector<ParamChange>* batch_ = nullptr;  ///< inside resetToDefaults
    std::string axisShown_, saliencyShown_;      ///< the texts last reported
    QLineEdit* axisEdit_ = nullptr;
    QButtonGroup* axisButtons_ = nullptr;
    QLineEdit* saliencyFileEdit_ = nullptr;
    QPushButton* brushButton_ = nullptr;
    QDoubleSpinBox* brushRadius_ = nullptr;
    QCheckBox* brushErase_ = nullptr;
    QPushButton* brushApply_ = nullptr;
    QPushButton* brushClear_ = nullptr;
    QLabel* brushStatus_ = nullptr;
    QString brushError_;

    std::vector<core::ParamInfo> infos_;
    ParamEditors editors_;
    QPushButton* planButton_;
    QPushButton* resetButton_;
    QRadioButton* segmentationView_;
    QRadioButton* saliencyView_;
    QLabel* summary_;
    QTreeWidget* legend_;
    QPushButton* setupsButton_ = nullptr;
    QListWidget* setupList_ = nullptr;
    QLabel* setupsStatus_ = nullptr;
    QLabel* warnings_;
    QScrollArea* warningsArea_ = nullptr;
};

} // namespace fresa::app
