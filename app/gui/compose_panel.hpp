// Fresa — the "Compose" side panel: rigged characters, remove / detach / replace on their joints with a live select-value preview, the composition off the UI thread, and its inspection (weights per joint, posing), saving and hand-over to the Plan workspace (seed chapter 4).
// SPDX-License-Identifier: GPL-3.0-or-later
//
// What it does, in the order of the seed's workflow (4.1, 4.2.7):
// - Characters are loaded in the background (composer::loadCharacter: glTF through
//   tinygltf, FBX / X / Collada through assimp); each shows in a list and is drawn in the
//   view's Compose scene with its skeleton.
// - The joint tree (QTreeWidget "jointTree") shows the skeleton of the character chosen in
//   the "Show" list (an input, or the result once composed). Picking a joint in the tree or
//   clicking it in the view selects it.
// - On an input: choose the operation (remove, detach, replace; for replace the donor
//   character and joint) and the hardness h in (-1, 1) (eq. 4.2; a slider in hundredths).
//   The select values of that operation (composer::computeSelection, seed 4.2.2) are
//   previewed live as per-vertex colour and transparency (seed Fig. 4.6: transparent where
//   s is near 0, opaque where it is near 1; for a replace the donor is previewed too, as the
//   donor side). A preview of a superseded request is dropped.
// - Operations are queued (list "operationQueue"), removable, and run together with Run
//   (composer::compose, seed 4.2.7) in the background with progress and Cancel.
// - On the result: the weights of the joint chosen in the tree as a heat map, and a pose
//   slider (degrees) turning that joint about one of its local axes, drawn by linear blend
//   skinning (poseLinearBlend) so that the deformation shows.
// - Save result... writes glTF 2.0 as `fresa compose -o` does (composer::saveCharacterGltf,
//   with the polygon layout OBJ beside it); Send to Plan computes composer::fabricationMesh
//   in the background and emits sendToPlan with it.
// Units: the characters' own (the file's; the panel never scales).
#pragma once

#include "gui/compose_worker.hpp"
#include "gui/param_editors.hpp"
#include "gui/progress_widget.hpp"

#include "fresa/composer/compose.hpp"
#include "fresa/core/mesh.hpp"

#include <QWidget>

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

class QComboBox;
class QDoubleSpinBox;
class QUndoStack;
class QLabel;
class QListWidget;
class QPushButton;
class QSlider;
class QTreeWidget;

namespace fresa::app {

class ModelView;

class ComposePanel final : public QWidget {
    Q_OBJECT
public:
    /// `view` (not owned, must outlive the panel) gets the Compose scene: the panel calls
    /// setComposeFigures / setComposeHighlight / setComposeColouring on it and listens to
    /// its composeJointPicked. It does not switch the view's scene: the window does
    /// (ModelView::Scene::Compose while this workspace is shown).
    explicit ComposePanel(ModelView* view, QWidget* parent = nullptr);
    ~ComposePanel() override;

    // --- Characters ------------------------------------------------------------------------
    /// Starts loading `path` in the background (a load still running is cancelled): then
    /// characterLoaded(index) or loadFailed(message). Returns the progress.
    std::shared_ptr<QtProgress> loadCharacter(const QString& path);
    bool loading() const { return loader_.busy(); }
    int characterCount() const { return static_cast<int>(characters_.size()); }
    std::shared_ptr<const composer::Character> character(int index) const;
    /// Removes input `index` and every queued operation that uses it (the result stays).
    void removeCharacter(int index);

    // --- What the tree shows -----------------------------------------------------------------
    /// Shows input `index` (0-based) in the tree and the view, or the result with
    /// showResult(). False when out of range / no result.
    bool showCharacter(int index);
    bool showResult();
    bool showingResult() const { return shown_ < 0 && result_ != nullptr; }
    int shownCharacter() const { return shown_; }
    /// Selects joint `joint` of what is shown (as a click in the tree or the view does):
    /// on an input, the operation's joint (preview follows); on the result, the joint of
    /// the weight map and the posing. -1 clears. False when out of range.
    bool selectJoint(int joint);
    int selectedJoint() const { return joint_; }
    /// The joint tree (one item per joint, its index in column 0's Qt::UserRole data).
    QTreeWidget* jointTree() const { return tree_; }

    // --- The operation and its preview ----------------------------------------------------
    void setOperation(composer::Operation op);
    composer::Operation operation() const;
    /// h in (-1, 1); the slider's resolution is 0.01 (rounded). Outside: core::UsageError.
    void setHardness(double h);
    double hardness() const;
    /// Donor of a replace: input index and its joint (neither root nor leaf).
    bool setDonor(int character, int joint);
    /// The last preview shown (empty before the first): the select values of the shown
    /// character for the chosen joint and hardness (and of the donor for a replace).
    std::shared_ptr<const SelectionOutcome> preview() const { return preview_; }
    bool previewing() const { return selector_.busy(); }

    // --- The replace placement (seed 4.1) ---------------------------------------------------
    /// The user's move of a replace's donor part after the automatic alignment
    /// (composer::DonorPlacement: translation in the characters' unit, rotation in degrees
    /// about the receiver frame's X, Y, Z, uniform scale; rotation and scale about the
    /// receiver joint). While a replace with a donor joint is set up, the donor's part
    /// (detachedPart) is drawn over the receiver where it will go, with a box gizmo
    /// (ModelView::setComposePlacement); the gizmo and the spin boxes ("placementTx", ...,
    /// "placementScale") edit the same value and follow each other. queueOperation copies it
    /// into the queued replace. One undo step per drag, per Reset, per setPlacement, and per
    /// run of spin-box steps (merged within 1.5 s).
    /// Throws core::UsageError for a non-finite value or a scale <= 0.
    void setPlacement(const composer::DonorPlacement& placement);
    const composer::DonorPlacement& placement() const { return placement_; }
    /// Back to the automatic alignment (identity placement), one undo step.
    void resetPlacement();
    /// composer::donorTransform of the pending replace (the shown input's selected joint, the
    /// donor joint, placement()); nullopt unless a complete replace is set up.
    std::optional<composer::Matrix4> placementTransform() const;
    /// The undo stack the placement commands go to: the window's when set (the lead wires
    /// MainWindow::undoStack() here), else the panel's own. Not owned when set.
    void setUndoStack(QUndoStack* stack);
    QUndoStack* undoStack() const { return undo_; }

    // --- The queue ------------------------------------------------------------------------
    /// Appends the chosen operation (shown character, selected joint, hardness; donor for a
    /// replace). False, with queueFailed(message), when the joint is a root or a leaf or a
    /// replace has no donor.
    bool queueOperation();
    void removeQueued(int row);
    int queuedCount() const { return static_cast<int>(queue_.size()); }
    /// Queued operations with indices into the panel's character list.
    const std::vector<composer::ComposeOperation>& queue() const { return queue_; }

    // --- Run and the result ---------------------------------------------------------------
    /// Runs composer::compose on the queue with the editors' parameters (only the inputs
    /// the queue uses are passed). Null (and composeFailed) for an empty queue or a bad
    /// parameter. A run still going is cancelled first.
    std::shared_ptr<QtProgress> run();
    /// Cancels the load, preview, run and fabrication mesh (Cancel button).
    void cancel();
    bool running() const { return composer_.busy(); }
    std::shared_ptr<const composer::ComposeResult> result() const { return result_; }
    /// The posing of the result: joint (the selected one), degrees about its local axis
    /// (0 X, 1 Y, 2 Z). Redraws the result; the positions drawn are posedPositions().
    void setPose(double degrees);
    void setPoseAxis(int axis);
    double poseDegrees() const;
    const std::vector<core::Vec3>& posedPositions() const { return posed_; }
    /// The joint positions drawn with the pose (posedJointPositions; the rest positions when
    /// not posed). Same order as the result's joints.
    const std::vector<core::Vec3>& posedJoints() const { return posedJoints_; }
    /// Writes the result as glTF 2.0 (.gltf or .glb) with the polygon layout OBJ beside it.
    /// Throws core::OutputError / core::InputError (the panel's button shows the message).
    composer::SaveReport saveResult(const QString& path);
    /// Starts the fabrication mesh of the result in the background; sendToPlan follows (or
    /// sendFailed). Null without a result.
    std::shared_ptr<QtProgress> sendToPlan();
    bool fabricating() const { return fabricator_.busy(); }

    /// Parameter editors: selection (except hardness, which the slider sets) and
    /// fabrication names (selectionParamTable, fabricationParamTable). False for an unknown
    /// name; core::UsageError for a bad value.
    bool setValue(const std::string& name, const std::string& text);
    composer::ComposeParams composeParams() const;
    composer::FabricationParams fabricationParams() const;

Q_SIGNALS:
    /// A long step started (for the status-bar ProgressWidget::track) / ended (finish()).
    void progressStarted(std::shared_ptr<fresa::app::QtProgress> progress, const QString& what);
    void progressEnded();
    void characterLoaded(int index);
    void loadFailed(const QString& message);
    void previewShown();
    void queueFailed(const QString& message);
    void composed();
    void composeFailed(const QString& message);
    void composeCancelled();
    /// The composed result's closed, manifold rest-pose surface (composer::fabricationMesh,
    /// the character's unit) for the Plan workspace, and a name for it ("<base>_composed").
    void sendToPlanReady(std::shared_ptr<const fresa::core::Mesh> mesh, const QString& name);
    void sendFailed(const QString& message);

private:
    void onLoaded(const std::shared_ptr<CharacterLoadOutcome>& outcome);
    void onPreview(const std::shared_ptr<SelectionOutcome>& outcome);
    void onComposed(const std::shared_ptr<ComposeOutcome>& outcome);
    void fillShowList();
    void fillTree();
    void fillDonorJoints();
    void fillQueue();
    void requestPreview();
    void redraw(bool refit);
    void updateState();
    const composer::Character* shownCharacter_() const;
    /// Shows `p` in the spin boxes and the view without an undo step (undo / redo, drags).
    void applyPlacement(const composer::DonorPlacement& p);
    void pushPlacement(const composer::DonorPlacement& before, const composer::DonorPlacement& after, bool mergeable);
    void updatePlacementPreview();
    composer::DonorPlacement spinPlacement() const;
    int donorJoint() const;
    friend class PlacementCommand;

    ModelView* view_;
    std::vector<std::shared_ptr<const composer::Character>> characters_;
    std::vector<QString> paths_;
    int shown_ = -1;  ///< input shown, -1: the result (or nothing)
    int joint_ = -1;
    std::vector<composer::ComposeOperation> queue_;
    std::shared_ptr<const SelectionOutcome> preview_;
    std::uint64_t previewRequest_ = 0;
    std::shared_ptr<const composer::ComposeResult> result_;
    std::vector<core::Vec3> posed_, posedJoints_;
    composer::DonorPlacement placement_;
    std::optional<composer::DonorPlacement> dragStart_;
    QUndoStack* ownUndo_;
    QUndoStack* undo_;
    bool filling_ = false;

    ParamEditors selectionEditors_, fabricationEditors_;
    QPushButton* loadButton_;
    QComboBox* showBox_;
    QTreeWidget* tree_;
    QComboBox* operationBox_;
    QComboBox* donorBox_;
    QComboBox* donorJointBox_;
    QSlider* hardnessSlider_;
    QLabel* hardnessLabel_;
    QDoubleSpinBox* placeSpin_[7];  ///< tx, ty, tz, rx, ry, rz, scale
    QPushButton* placeReset_;
    QPushButton* queueButton_;
    QListWidget* queueList_;
    QPushButton* unqueueButton_;
    QPushButton* runButton_;
    QPushButton* cancelButton_;
    QLabel* status_;
    QLabel* summary_;
    QSlider* poseSlider_;
    QLabel* poseLabel_;
    QComboBox* poseAxisBox_;
    QPushButton* saveButton_;
    QPushButton* sendButton_;

    // Declared last: destroyed first, so no worker thread outlives what it posts to.
    CharacterLoadWorker loader_;
    SelectionWorker selector_;
    ComposeWorker composer_;
    FabricationWorker fabricator_;
};

} // namespace fresa::app
