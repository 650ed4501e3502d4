// Fresa — the 3D view: a QVTKOpenGLNativeWidget showing the model as a lit surface, the
// mesh-check highlighting, orientation axes and a size hint. All VTK stays in the .cpp.
// SPDX-License-Identifier: GPL-3.0-or-later
#pragma once

#include "gui/model_setup_stock.hpp"

#include "fresa/cam/dexel_stock.hpp"
#include "fresa/cam/job.hpp"
#include "fresa/core/check.hpp"
#include "fresa/core/mesh.hpp"

#include <QImage>
#include <QWidget>

#include <Eigen/Geometry>

#include <array>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace fresa::app {

class SaliencyBrush;

class ModelView final : public QWidget {
    Q_OBJECT
public:
    /// Camera directions, Z up (the machine's convention, ARCHITECTURE.md). "Front" looks
    /// along +Y, i.e. from -Y towards the model.
    enum class Direction { Front, Back, Left, Right, Top, Bottom, Iso };
    /// Which model axis points up on screen: Z (the machine, the default) or Y (the
    /// convention of many OBJ/glTF models). The views above follow it.
    enum class UpAxis { Z, Y };

    explicit ModelView(QWidget* parent = nullptr);
    ~ModelView() override;

    /// Must be called before the QApplication is created (VTK needs an OpenGL 3.2 core
    /// context; Qt picks the format of every context from this default).
    static void installDefaultSurfaceFormat();
    /// "9.1.0": for the About box.
    static QString vtkVersionText();

    /// Shows `mesh` and highlights the problems in `report`; fits the camera (Iso).
    void setModel(const core::Mesh& mesh, const core::CheckReport& report);
    void clearModel();

    /// The plan result, in the prepared model's frame (mm): `segmentation` as from
    /// cam::segmentationMesh (per-face chart colours; per-face saliency in [0, 1] as the
    /// face scalar), the rotation axis as the line `centre + t * axis` (axis unit), and the
    /// stock cylinder (`stockDiameter`, `stockLength` mm) centred at `centre` along `axis`.
    /// Drawn in the machine frame: everything moved so that the rotation axis is machine X
    /// through the origin (the stock's centre), as the rotary module holds the stock; the
    /// view presets then look at the stock as it sits in the machine. Drawn while the Plan
    /// scene is selected; fits the camera when it is.
    void setPlan(const core::Mesh& segmentation, const core::Vec3& centre, const core::Vec3& axis,
                 double stockDiameter, double stockLength);
    void clearPlan();
    bool hasPlan() const;
    /// Plan scene: one setup of the fabrication sequence (seed A.3.5) instead of the model:
    /// its stock (translucent) around its target, in the setup frame (the tool comes from
    /// +Z; a side setup's stock frame is shifted by -stockLength/2 along X so that its axis
    /// is the scene's). clearSetupPreview() shows the model again; so does a new plan.
    void setSetupPreview(const core::Mesh& stock, const core::Mesh& target, bool side, double stockLength);
    void clearSetupPreview();
    bool setupPreviewShown() const;
    /// The toolpath scene of `job`, made from `plan` (its prepared model, mm, per-face
    /// charts, stock): the selected setup (showSetup) drawn in its work coordinates (job.hpp:
    /// the model mapped by job.modelToStock / modelCentre + (L/2, 0, 0), then setup.frame;
    /// X along the rotary axis, the tool along -Z): the model with the setup's charts in
    /// clay and the rest in grey, the stock cylinder's outline, and the setup's toolpaths
    /// as lines, each operation in operationColour(i) (job_worker.hpp): cuts in full
    /// colour, ramps lighter, links duller and thinner, rapids grey and dashed; a legend
    /// names them. `job` is kept (shared) and must not change. Shows setup 0; drawn while
    /// the Toolpaths scene is selected, and fits the camera when it is.
    void setJob(std::shared_ptr<const cam::Job> job, const cam::JobPlan& plan);
    /// Shows setup `index` (0-based) of the job; ignored when out of range.
    void showSetup(int index);
    void clearJob();
    bool hasJob() const;
    /// The setup shown (-1 without a job).
    int shownSetup() const;
    /// Which scene the view draws: the opened model with its check highlighting, the plan
    /// (falls back to the model while there is no plan), the toolpaths of one setup
    /// (falls back to the plan, then the model, while there is no job), or the simulation
    /// (falls back to the toolpaths, the plan, then the model, until setSimulationStock).
    /// The Compose scene (setComposeFigures) stands alone: it shows the characters (or the
    /// composed result) and none of the other scenes' geometry.
    enum class Scene { Model, Plan, Toolpaths, Simulate, Compose };
    void setScene(Scene scene);
    /// Plan colouring: chart colours (false) or the saliency heat map with its scale (true).
    void setSaliencyColouring(bool saliency);

    void setEdgesVisible(bool visible);
    void setProblemsVisible(bool visible);
    void fit();
    void setDirection(Direction direction);
    void setUpAxis(UpAxis up);

    /// The live tool marker of the Machine workspace: a magenta cone whose tip is at (x, y,
    /// z), mm in work coordinates (the program's own numbers, the frame the toolpath scene
    /// draws a setup in), its axis along +Z. `a` (degrees) is the machine's A: in the
    /// toolpath scene the model and stock of a side setup are turned about work X by A minus
    /// the setup's A index, as the rotary module turns the part. Drawn in the toolpath scene
    /// only (the other scenes use the model's or the machine's frame, not the work frame).
    void setToolMarker(double x, double y, double z, double a);
    /// Hides the marker (e.g. when the controller is disconnected) and undoes the turn.
    void hideToolMarker();
    bool toolMarkerVisible() const;

    // --- The Simulate scene ----------------------------------------------------------------
    // Geometry comes in the stock frame (dexel_stock.hpp: rotary axis +X, x in [0, length],
    // mm) and is drawn through the simulation frame (setSimulationFrame), which the
    // playback sets to the current setup's work coordinates at the current A, so the part
    // turns about X as the rotary module turns it and the tool stays upright along +Z.

    /// The job's stock cylinder (mm): the scene exists from here on (camera bounds).
    void setSimulationStock(double diameter, double length);
    /// The verified part (stock frame) coloured by `deviation` (mm, one per part vertex;
    /// > 0 leftover, < 0 gouge) through a diverging map with its scale: gouge red, within
    /// +-tolerance green to white, leftover blue; saturated at +-max(5 tolerance, 0.5 mm).
    void setSimulatedPart(const core::Mesh& part, const std::vector<double>& deviation, double tolerance);
    void clearSimulatedPart();
    bool hasSimulatedPart() const;
    /// The playback stock (stock frame, mm), drawn in clay.
    void setPlaybackStock(const core::Mesh& stock);
    void clearPlaybackStock();
    /// Which of the two the scene shows: the verified part (with the colour scale) or the
    /// playback stock (with the tool).
    enum class SimulationLayer { Part, Playback };
    void setSimulationLayer(SimulationLayer layer);
    SimulationLayer simulationLayer() const;
    /// Stock frame -> drawn frame (rigid), for the part, the playback stock and the finding
    /// marker; identity by default. Refits the camera when the frame moves the stock's box.
    void setSimulationFrame(const Eigen::Isometry3d& stockToView);
    /// The cutter drawn with its tip at `tip` (mm, drawn frame), along +Z: the flutes
    /// (cutter.diameter, fluteLength; ball and bull ends rounded) and the shank up to
    /// `stickout` mm. Shown with the playback layer.
    void setSimulationTool(const core::Vec3& tip, const cam::SimCutter& cutter, double stickout);
    void hideSimulationTool();
    bool simulationToolVisible() const;
    /// A marker (a yellow sphere with a ring) at `stockPoint` (stock frame, mm), e.g. a
    /// verification finding's place; drawn in both layers.
    void setFindingMarker(const core::Vec3& stockPoint);
    void hideFindingMarker();
    bool findingMarkerVisible() const;
    /// The scene's title line (top left), e.g. the setup and line of the playback.
    void setSimulationTitle(const std::string& title);
    /// Removes the whole Simulate scene (a new job, or none).
    void clearSimulation();
    bool hasSimulation() const;

    // --- The stock preview of the Model scene ---------------------------------------------
    /// Draws the stock cylinder around the opened model as the planner will place it
    /// (previewStock: the model scaled to `preview.modelHeight`, fitted on the axis), in the
    /// model's own frame (the cylinder is drawn at the stock's size / scale), half
    /// transparent with its outline, the rotation axis as a line through it, and a label
    /// with the stock size in mm, the scale and whether the model fits. Drawn in the Model
    /// scene; kept (and recomputed) across setModel; the camera fit includes it. A model
    /// the preview cannot use (no faces, zero size) shows no cylinder.
    void setStockPreview(const StockPreview& preview);
    void clearStockPreview();
    /// The preview of the current model (none without a preview or a usable model).
    std::optional<StockPreviewFit> stockPreviewFit() const;
    /// True when the cylinder is drawn now (Model scene, a model, a preview).
    bool stockPreviewShown() const;
    /// The cylinder actor's bounds (xmin, xmax, ymin, ymax, zmin, zmax; mm, model frame).
    std::array<double, 6> stockPreviewBounds() const;
    std::string stockPreviewLabel() const;

    // --- The saliency brush of the Plan scene (seed A.3.3, Fig. A.6d) --------------------
    // setPlan makes a SaliencyBrush on the segmentation mesh (its face scalars are the
    // computed saliency). While the brush is active, the Plan scene shows the heat map and
    // the left mouse button paints (Shift: erases) the faces within the radius of the point
    // under the mouse (a vtkCellPicker with a static cell locator on the plan surface); the
    // right button still zooms, the middle one pans. A wire sphere shows the brush.

    /// The brush of the plan shown; nullptr without a plan with saliency.
    SaliencyBrush* saliencyBrush() const;
    void setBrushActive(bool on);
    bool brushActive() const;
    void setBrushRadius(double radiusMm);  ///< mm, > 0 (default 3)
    double brushRadius() const;
    void setBrushErasing(bool erasing);
    /// One dab at `modelPoint` (the segmentation mesh's frame, mm) with the brush radius:
    /// paints (or erases) and recolours the changed faces. Returns the faces changed; 0
    /// without a brush. Emits brushPainted.
    std::size_t brushAt(const core::Vec3& modelPoint, bool erase);
    /// Picks the plan surface at display pixel (x, y) (VTK display coordinates: device
    /// pixels from the bottom left) and dabs there; the mouse does this. Returns the faces
    /// changed; nullopt when nothing of the plan surface is under the pixel.
    std::optional<std::size_t> brushAtPixel(int x, int y, bool erase);
    /// The point of the plan surface under display pixel (x, y), in the segmentation
    /// mesh's frame (mm); nullopt when none.
    std::optional<core::Vec3> pickPlanPoint(int x, int y);
    /// Removes all the paint (the computed values come back).
    void clearBrush();

    // --- The Compose scene (seed chapter 4) --------------------------------------------------
    /// One rigged character as the Compose scene draws it: its surface with per-vertex
    /// colours and transparency (the select values of Fig. 4.6, a joint's weights) and its
    /// skeleton over it (joints as spheres, bones as lines from each joint to its parent),
    /// drawn in an overlay layer so the skeleton stays visible inside an opaque surface.
    struct ComposeFigure {
        core::Mesh mesh;                 ///< the surface in the character's frame and unit (posed or rest)
        /// Per vertex in [0, 1], coloured through the scene's colour map (setComposeColouring);
        /// empty: the model's clay colour.
        std::vector<double> scalar;
        /// Per vertex opacity in [0, 1] (values outside are clamped); empty: opaque.
        std::vector<double> opacity;
        std::vector<core::Vec3> joints;  ///< joint positions, same frame as the mesh
        std::vector<int> parents;        ///< per joint: parent index, -1 for a root
        std::string label;               ///< drawn above the figure
    };
    /// Shows `figures` side by side along X (figure 0 in its own frame, each next one moved
    /// by the previous widths plus a gap: a view offset only, data frames are unchanged).
    /// `refit`: fit the camera (when the Compose scene is shown). The highlight is kept when
    /// it is still in range.
    void setComposeFigures(std::vector<ComposeFigure> figures, bool refit);
    void clearCompose();
    bool hasCompose() const;
    int composeFigureCount() const;
    /// How the figures' scalars are coloured, with the scale's title: Select (discarded 0:
    /// slate blue -> kept 1: clay) or Weight (heat map, 0 blue -> 1 red).
    enum class ComposeColouring { Select, Weight };
    void setComposeColouring(ComposeColouring colouring, const std::string& title);
    /// Highlights joint `joint` of figure `figure` (a larger yellow sphere, its subtree's
    /// bones in yellow); -1: none.
    void setComposeHighlight(int figure, int joint);
    /// The joint whose drawn sphere is nearest to display pixel (x, y) (VTK display
    /// coordinates: device pixels from the bottom left), within 14 pixels; nullopt when none
    /// or when the Compose scene is not shown. A left click (press and release within 4
    /// pixels) in the Compose scene does this and emits composeJointPicked.
    std::optional<std::pair<int, int>> pickComposeJoint(int x, int y);
    /// The display pixel of joint `joint` of figure `figure` (for tests); nullopt out of range.
    std::optional<std::pair<int, int>> composeJointPixel(int figure, int joint);

    /// The incoming part of a replace (seed 4.1: "the user can then translate, rotate and
    /// scale it"), drawn over its receiver figure where it will go, with a box gizmo
    /// (vtkBoxWidget2) around it: drag the box (left button inside) to move it, a face (left)
    /// to rotate it, anywhere with the right button to scale it uniformly. The part moves at
    /// once; composePlacementMoved reports the new transform while dragging and when released.
    struct ComposePlacementPart {
        core::Mesh mesh;                 ///< the part's surface in the donor's model frame
        std::vector<core::Vec3> joints;  ///< the part's joints, donor frame
        std::vector<int> parents;        ///< per joint: parent index into `joints`, -1 for none
        /// Donor model frame -> the receiver figure's frame (composer::donorTransform).
        Eigen::Matrix4d transform = Eigen::Matrix4d::Identity();
    };
    /// Shows `part` over figure `figure` (its view offset is applied) with the gizmo placed
    /// around the moved part. An out-of-range figure or an empty mesh clears it.
    void setComposePlacement(int figure, ComposePlacementPart part);
    /// A new transform for the shown part (spin boxes, undo): the part and the gizmo move.
    void setComposePlacementTransform(const Eigen::Matrix4d& transform);
    void clearComposePlacement();
    bool hasComposePlacement() const;
    /// The part's current transform (donor frame -> receiver figure frame), a drag included.
    Eigen::Matrix4d composePlacementTransform() const;
    /// The moved part's vertices in the receiver figure's frame (what is drawn, without the
    /// view offset); empty when none.
    std::vector<core::Vec3> composePlacementVertices() const;
    /// Applies `delta` (an affine map of the receiver figure's frame) to the gizmo's box as a
    /// drag does and runs the gizmo's own handler (for tests and scripted use): the part
    /// moves and composePlacementMoved(delta * transform, finished) follows.
    void dragComposePlacement(const Eigen::Matrix4d& delta, bool finished);
    /// The display pixel (VTK: from the bottom left) of the gizmo's centre handle; nullopt
    /// when no part is shown or the Compose scene is not.
    std::optional<std::pair<int, int>> composePlacementPixel();

    /// Renders now and returns the view's pixels (for screenshots).
    QImage grabView();

Q_SIGNALS:
    /// After every dab and clear: how many faces are painted, of how many.
    void brushPainted(std::size_t painted, std::size_t faces);
    /// A joint was clicked in the Compose scene: figure index, joint index.
    void composeJointPicked(int figure, int joint);
    /// The replace part's gizmo was dragged: its new transform (donor frame -> receiver
    /// figure frame); `finished` on the button's release (one undo step per drag).
    void composePlacementMoved(const Eigen::Matrix4d& transform, bool finished);

protected:
    void resizeEvent(QResizeEvent* event) override;
    /// Left clicks on the 3D widget in the Compose scene (pickComposeJoint).
    bool eventFilter(QObject* watched, QEvent* event) override;

private:
    struct Impl;
    std::unique_ptr<Impl> d_;
};

} // namespace fresa::app
