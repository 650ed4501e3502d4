// Fresa — the 3D view: a QVTKOpenGLNativeWidget showing the model as a lit surface, the
// mesh-check highlighting, orientation axes and a size hint. All VTK stays in the .cpp.
// SPDX-License-Identifier: GPL-3.0-or-later
#pragma once

#include "fresa/cam/job.hpp"
#include "fresa/core/check.hpp"
#include "fresa/core/mesh.hpp"

#include <QImage>
#include <QWidget>

#include <memory>

namespace fresa::app {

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
    /// (falls back to the model while there is no plan), or the toolpaths of one setup
    /// (falls back to the plan, then the model, while there is no job).
    enum class Scene { Model, Plan, Toolpaths };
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

    /// Renders now and returns the view's pixels (for screenshots).
    QImage grabView();

protected:
    void resizeEvent(QResizeEvent* event) override;

private:
    struct Impl;
    std::unique_ptr<Impl> d_;
};

} // namespace fresa::app
