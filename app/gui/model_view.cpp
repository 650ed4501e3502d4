// SPDX-License-Identifier: GPL-3.0-or-later
#include "gui/model_view.hpp"

#include "gui/highlight_colors.hpp"
#include "gui/job_worker.hpp"
#include "gui/saliency_brush.hpp"
#include "gui/text_format.hpp"
#include "gui/vtk_adapter.hpp"

#include "fresa/core/error.hpp"

#include <QMouseEvent>
#include <QResizeEvent>
#include <QSurfaceFormat>
#include <QTimer>
#include <QVBoxLayout>

#include <Eigen/Geometry>

#include <QVTKOpenGLNativeWidget.h>
#include <vtkActor.h>
#include <vtkAxesActor.h>
#include <vtkCamera.h>
#include <vtkCaptionActor2D.h>
#include <vtkCornerAnnotation.h>
#include <vtkGenericOpenGLRenderWindow.h>
#include <vtkInteractorStyleTrackballCamera.h>
#include <vtkLightKit.h>
#include <vtkNew.h>
#include <vtkPolyData.h>
#include <vtkPolyDataMapper.h>
#include <vtkPolyDataNormals.h>
#include <vtkProperty.h>
#include <vtkRenderWindowInteractor.h>
#include <vtkRenderer.h>
#include <vtkCellArray.h>
#include <vtkCellData.h>
#include <vtkConeSource.h>
#include <vtkCylinderSource.h>
#include <vtkMatrix4x4.h>
#include <vtkPoints.h>
#include <vtkUnsignedCharArray.h>
#include <vtkLineSource.h>
#include <vtkLookupTable.h>
#include <vtkScalarBarActor.h>
#include <vtkTransform.h>
#include <vtkTextActor.h>
#include <vtkTextProperty.h>
#include <vtkOrientationMarkerWidget.h>
#include <vtkVersion.h>
#include <vtkAppendPolyData.h>
#include <vtkDoubleArray.h>
#include <vtkPointData.h>
#include <vtkSphereSource.h>
#include <vtkTransformPolyDataFilter.h>
#include <vtkObjectFactory.h>
#include <vtkCallbackCommand.h>
#include <vtkCellPicker.h>
#include <vtkCommand.h>
#include <vtkStaticCellLocator.h>
#include <vtkBillboardTextActor3D.h>
#include <vtkBoxRepresentation.h>
#include <vtkBoxWidget2.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>
#include <string>
#include <tuple>

namespace fresa::app {
namespace {

/// One highlighted problem kind: its geometry in the view and its line in the legend.
struct Overlay {
    vtkNew<vtkPolyDataMapper> mapper;
    vtkNew<vtkActor> actor;
    vtkNew<vtkTextActor> legend;
    std::size_t count = 0;
    const char* label = "";
};

void styleText(vtkTextProperty* p, int size, Colour c)
{
    p->SetFontSize(size);
    p->SetColor(c.rf(), c.gf(), c.bf());
    p->SetFontFamilyToArial();
    // A shadow keeps light text readable on both ends of the background gradient.
    p->ShadowOn();
    p->SetShadowOffset(1, -1);
}

/// Trackball camera without VTK's one-letter keys: 'e'/'q' would end the interactor,
/// '3' switches to stereo and 'w' to wireframe behind the menus' back. The window's menu
/// shortcuts own the keyboard.
class TrackballStyle final : public vtkInteractorStyleTrackballCamera {
public:
    static TrackballStyle* New();
    vtkTypeMacro(TrackballStyle, vtkInteractorStyleTrackballCamera)
    void OnChar() override {}
    void OnKeyPress() override {}
};
vtkStandardNewMacro(TrackballStyle);

} // namespace

struct ModelView::Impl {
    QVTKOpenGLNativeWidget* widget = nullptr;
    vtkNew<vtkGenericOpenGLRenderWindow> window;
    vtkNew<vtkRenderer> renderer;
    vtkNew<vtkPolyDataNormals> normals;
    vtkNew<vtkPolyDataMapper> modelMapper;
    vtkNew<vtkActor> model;
    vtkNew<vtkProperty> backFaces;
    std::array<Overlay, 6> overlays;  // order: see Kind
    vtkNew<vtkAxesActor> axes;
    vtkNew<vtkOrientationMarkerWidget> axesWidget;
    vtkNew<vtkCornerAnnotation> sizeHint;
    vtkNew<vtkTextActor> emptyHint;
    // The plan scene.
    vtkNew<vtkPolyDataNormals> planNormals;
    vtkNew<vtkPolyDataMapper> planMapper;
    vtkNew<vtkActor> planActor;
    vtkNew<vtkLookupTable> heat;
    vtkNew<vtkScalarBarActor> heatBar;
    vtkNew<vtkLineSource> axisLine;
    vtkNew<vtkActor> axisActor;
    vtkNew<vtkCylinderSource> stockSurface;
    vtkNew<vtkActor> stockSurfaceActor;
    vtkNew<vtkCylinderSource> stockWire;
    vtkNew<vtkActor> stockWireActor;
    vtkNew<vtkTransform> stockPlacement;
    vtkNew<vtkTransform> machineFrame;  ///< prepared-model frame -> machine frame (axis = X)
    bool hasPlan = false;
    // A setup of the fabrication sequence (A.3.5) in the plan scene, instead of the model.
    vtkNew<vtkPolyDataMapper> setupStockMapper, setupTargetMapper;
    vtkNew<vtkActor> setupStockActor, setupTargetActor;
    vtkNew<vtkTransform> setupPlacement;
    bool setupShown = false, setupSide = false;
    /// The plan surface with its normals, the mapper's own input (no pipeline upstream),
    /// so that repainting its saliency re-uploads colours without recomputing normals.
    vtkSmartPointer<vtkPolyData> planSurface;
    vtkDoubleArray* planSaliency = nullptr;  ///< planSurface's "Scalar" cell array
    vtkNew<vtkStaticCellLocator> planLocator;
    vtkNew<vtkCellPicker> picker;

    // The saliency brush.
    std::unique_ptr<SaliencyBrush> brush;
    bool brushOn = false;
    bool brushErase = false;
    bool stroking = false;
    double brushRadius = 3.0;
    vtkNew<vtkSphereSource> brushSphere;
    vtkNew<vtkActor> brushCursor;
    bool cursorShown = false;
    vtkNew<vtkCallbackCommand> mouse;
    ModelView* owner = nullptr;
    static void onMouse(vtkObject* caller, unsigned long event, void* self, void* callData);
    void setupBrush();
    bool brushing() const { return brushOn && brush != nullptr && showingPlan(); }

    // The stock preview of the Model scene.
    std::optional<StockPreview> preview;
    std::optional<StockPreviewFit> previewFit;
    std::shared_ptr<const core::Mesh> previewMesh;  ///< the opened model (for the fit)
    vtkNew<vtkCylinderSource> previewSurface;
    vtkNew<vtkActor> previewSurfaceActor;
    vtkNew<vtkCylinderSource> previewWire;
    vtkNew<vtkActor> previewWireActor;
    vtkNew<vtkTransform> previewPlacement;
    vtkNew<vtkLineSource> previewAxisLine;
    vtkNew<vtkActor> previewAxisActor;
    vtkNew<vtkTextActor> previewLabel;
    void setupPreview();
    void updatePreview();
    bool previewShown() const { return shown() == 1 && previewFit.has_value(); }
    // The toolpath scene (work coordinates of the shown setup).
    std::shared_ptr<const cam::Job> job;
    std::vector<int> jobFaceChart;  ///< per face of the job's model: chart id (-1: none)
    cam::Stock jobStock;
    int setup = -1;
    vtkSmartPointer<vtkPolyData> jobModelData;
    vtkNew<vtkUnsignedCharArray> jobModelColours;
    vtkNew<vtkPolyDataNormals> jobNormals;
    vtkNew<vtkPolyDataMapper> jobModelMapper;
    vtkNew<vtkActor> jobModelActor;
    vtkNew<vtkTransform> jobModelPlacement;
    vtkNew<vtkPolyDataMapper> pathMapper;
    vtkNew<vtkActor> pathActor;     ///< cut, ramp and link moves
    vtkNew<vtkPolyDataMapper> linkMapper;
    vtkNew<vtkActor> linkActor;     ///< link moves, thinner
    vtkNew<vtkPolyDataMapper> rapidMapper;
    vtkNew<vtkActor> rapidActor;    ///< rapids, dashed
    vtkNew<vtkPolyDataMapper> jobStockMapper;
    vtkNew<vtkActor> jobStockActor;
    // The live tool marker (Machine workspace): a cone with its tip at the tool position.
    vtkNew<vtkConeSource> toolCone;
    vtkNew<vtkActor> toolActor;
    bool toolShown = false;
    double toolA = 0.0; ///< the machine's A, degrees
    // The simulate scene (stock frame geometry drawn through simFrame).
    bool simActive = false;
    double simDiameter = 0, simLength = 0;
    vtkNew<vtkTransform> simFrame;
    vtkNew<vtkPolyDataNormals> simPartNormals;
    vtkNew<vtkPolyDataMapper> simPartMapper;
    vtkNew<vtkActor> simPartActor;
    bool hasSimPart = false;
    vtkNew<vtkLookupTable> deviationColours;
    vtkNew<vtkScalarBarActor> deviationBar;
    vtkNew<vtkPolyDataNormals> simStockNormals;
    vtkNew<vtkPolyDataMapper> simStockMapper;
    vtkNew<vtkActor> simStockActor;
    bool hasSimStock = false;
    vtkNew<vtkPolyDataMapper> simToolMapper;
    vtkNew<vtkActor> simToolActor;
    bool simToolShown = false;
    cam::SimCutter simToolCutter;
    double simToolStickout = -1;
    vtkNew<vtkSphereSource> markerSphere;
    vtkNew<vtkSphereSource> markerRing;
    vtkNew<vtkActor> markerActor;
    vtkNew<vtkActor> markerRingActor;
    bool markerShown = false;
    core::Vec3 markerPoint = core::Vec3::Zero();  ///< stock frame
    /// Moves the marker to markerPoint through simFrame (spheres: only the position matters).
    void placeMarker()
    {
        const double p[4] = {markerPoint.x(), markerPoint.y(), markerPoint.z(), 1.0};
        double q[4];
        simFrame->GetMatrix()->MultiplyPoint(p, q);
        markerActor->SetPosition(q[0], q[1], q[2]);
        markerRingActor->SetPosition(q[0], q[1], q[2]);
    }
    vtkNew<vtkTextActor> simTitle;
    SimulationLayer simLayer = SimulationLayer::Part;
    double simBounds[6] = {-1, 1, -1, 1, -1, 1};
    std::vector<vtkSmartPointer<vtkTextActor>> jobLegend;
    vtkNew<vtkTextActor> jobTitle;
    double jobBounds[6] = {-1, 1, -1, 1, -1, 1};
    std::string jobSizeText;
    bool saliencyColouring = false;

    // The Compose scene: per figure a surface actor (main renderer) and skeleton actors (the
    // overlay renderer, layer 1, sharing the camera, so the bones show through the surface).
    struct ComposeActors {
        vtkSmartPointer<vtkActor> surface, joints, bones;
        vtkSmartPointer<vtkBillboardTextActor3D> label;
        double offset = 0.0;  ///< view offset along X
    };
    std::vector<ComposeFigure> composeData;
    std::vector<ComposeActors> composeActors;
    vtkNew<vtkRenderer> overlay;
    vtkNew<vtkPolyDataMapper> highlightJointMapper;
    vtkNew<vtkActor> highlightJoint;
    vtkNew<vtkPolyDataMapper> highlightBoneMapper;
    vtkNew<vtkActor> highlightBones;
    vtkNew<vtkLookupTable> selectColours;
    vtkNew<vtkScalarBarActor> composeBar;
    ComposeColouring composeColouring = ComposeColouring::Select;
    int highlightFigure = -1, highlightJointIndex = -1;
    double composeBounds[6] = {-1, 1, -1, 1, -1, 1};
    std::string composeSizeText;
    int pressX = 0, pressY = 0;  ///< Qt widget pixels of the left button press
    bool pressed = false;
    void setupComposeScene();
    void buildCompose();
    void buildComposeHighlight();
    bool showingCompose() const { return scene == Scene::Compose; }

    // The replace part's placement preview and its box gizmo (Compose scene).
    int placementFigure = -1;
    ComposePlacementPart placementPart;
    Eigen::Matrix4d placementTransform = Eigen::Matrix4d::Identity();
    /// The transform when the gizmo was last placed: the box's own transform is relative to it.
    Eigen::Matrix4d placementStart = Eigen::Matrix4d::Identity();
    vtkNew<vtkPolyDataMapper> placementSurfaceMapper, placementBoneMapper;
    vtkNew<vtkActor> placementSurface, placementBones;
    vtkNew<vtkBoxRepresentation> placementBox;
    vtkNew<vtkBoxWidget2> placementWidget;
    vtkNew<vtkCallbackCommand> placementCallback;
    bool placementWidgetOn = false;
    void setupComposePlacement();
    double placementOffset() const;
    void applyComposePlacement();
    void placeComposeGizmo();
    void onComposePlacementInteraction(bool finished);
    void updateComposePlacementVisibility(bool compose);

    Scene scene = Scene::Model;
    double planBounds[6] = {-1, 1, -1, 1, -1, 1};
    std::string modelSizeText, planSizeText;

    bool hasModel = false;
    bool problemsVisible = true;
    UpAxis upAxis = UpAxis::Z;
    Direction direction = Direction::Iso;
    double bounds[6] = {-1, 1, -1, 1, -1, 1};

    enum Kind { Boundary, NonManifoldEdge, Inconsistent, NonManifoldVertex, Degenerate, SelfIntersection };

    void setupScene();
    void setupPlanScene();
    void setupJobScene();
    void setupToolMarker();
    void setupSimulateScene();
    void buildDeviationColours(double tolerance);
    /// The stock cylinder's box through simFrame; true when it moved (the camera refits).
    bool updateSimBounds();
    /// Turns the toolpath scene's model and stock about work X by A minus the setup's own
    /// A index (side and rotary setups), as the rotary module turns the part.
    void applyToolRotation();
    void buildSetup(int index);
    bool showingSim() const { return scene == Scene::Simulate && simActive; }
    bool showingJob() const
    {
        return !showingSim() && (scene == Scene::Toolpaths || scene == Scene::Simulate) && job != nullptr;
    }
    bool showingPlan() const
    {
        return !showingSim() && !showingJob() &&
               (scene == Scene::Plan || scene == Scene::Toolpaths || scene == Scene::Simulate) && hasPlan;
    }
    /// 0 nothing, 1 model, 2 plan, 3 job, 4 simulation, 5 compose: what the view draws now.
    int shown() const
    {
        if (showingCompose()) return composeData.empty() ? 0 : 5;
        return showingSim() ? 4 : showingJob() ? 3 : showingPlan() ? 2 : hasModel ? 1 : 0;
    }
    void updatePlanColouring();
    void setupOverlay(Kind kind, Colour colour, const char* label);
    void updateVisibility();
    void layoutLegend();
    void render()
    {
        if (widget->isVisible()) window->Render();
    }
    /// One render for a burst of changes (the playback sets frame, tool and title per tick).
    bool renderQueued = false;
    void queueRender()
    {
        if (renderQueued) return;
        renderQueued = true;
        QTimer::singleShot(0, widget, [this] {
            renderQueued = false;
            render();
        });
    }
};

void ModelView::Impl::setupScene()
{
    window->AddRenderer(renderer);
    widget->setRenderWindow(window);

    // Dark slate at the bottom to a light blue-grey at the top: a neutral studio look on
    // which the warm model and the saturated highlight colours all stand out.
    renderer->GradientBackgroundOn();
    renderer->SetBackground(0.16, 0.18, 0.22);
    renderer->SetBackground2(0.62, 0.68, 0.76);

    // Key, fill, back and head lights that follow the camera: the model is lit from the
    // front whatever way the user turns it.
    vtkNew<vtkLightKit> lights;
    lights->AddLightsToRenderer(renderer);

    // Normals for smooth shading, but the file's orientation is shown as it is (no
    // consistency fix-up), so inverted faces look inverted; sharp CAD edges stay sharp.
    normals->ConsistencyOff();
    normals->AutoOrientNormalsOff();
    normals->SplittingOn();
    normals->SetFeatureAngle(40.0);
    modelMapper->SetInputConnection(normals->GetOutputPort());
    modelMapper->SetColorModeToDirectScalars();
    // Push the surface slightly back so highlighted faces and edges drawn on it win the
    // depth test instead of flickering.
    vtkMapper::SetResolveCoincidentTopologyToPolygonOffset();
    modelMapper->SetRelativeCoincidentTopologyPolygonOffsetParameters(2.0, 2.0);
    model->SetMapper(modelMapper);
    vtkProperty* p = model->GetProperty();
    p->SetColor(0.86, 0.80, 0.70);  // warm clay: reads as "material", not as a warning
    p->SetAmbient(0.10);
    p->SetDiffuse(0.85);
    p->SetSpecular(0.25);
    p->SetSpecularPower(30.0);
    p->SetEdgeColor(0.42, 0.39, 0.35);  // a shade of the surface: subtle, not a wireframe
    p->SetLineWidth(1.0);
    // Back faces in a cool grey-blue: the inside of a hole, or a model whose faces all
    // point inwards, is recognisable at a glance.
    backFaces->DeepCopy(p);
    backFaces->SetColor(0.50, 0.58, 0.70);
    model->SetBackfaceProperty(backFaces);
    model->VisibilityOff();
    renderer->AddActor(model);

    setupOverlay(Boundary, highlight::boundaryEdge, "boundary edges");
    setupOverlay(NonManifoldEdge, highlight::nonManifoldEdge, "non-manifold edges");
    setupOverlay(Inconsistent, highlight::inconsistentEdge, "inconsistent edges");
    setupOverlay(NonManifoldVertex, highlight::nonManifoldVertex, "non-manifold vertices");
    setupOverlay(Degenerate, highlight::degenerateFace, "degenerate faces");
    setupOverlay(SelfIntersection, highlight::selfIntersection, "self-intersecting faces");

    vtkNew<TrackballStyle> style;
    window->GetInteractor()->SetInteractorStyle(style);

    axes->SetTotalLength(1.0, 1.0, 1.0);
    axes->SetShaftTypeToCylinder();
    axes->SetCylinderRadius(0.03);
    axes->SetConeRadius(0.3);
    for (vtkCaptionActor2D* caption : {axes->GetXAxisCaptionActor2D(), axes->GetYAxisCaptionActor2D(),
                                       axes->GetZAxisCaptionActor2D()}) {
        caption->GetCaptionTextProperty()->ShadowOff();
        caption->GetCaptionTextProperty()->ItalicOff();
        caption->GetCaptionTextProperty()->SetColor(0.95, 0.95, 0.95);
    }
    axesWidget->SetOrientationMarker(axes);
    axesWidget->SetInteractor(window->GetInteractor());
    axesWidget->SetViewport(0.0, 0.0, 0.16, 0.22);
    axesWidget->SetEnabled(1);
    axesWidget->InteractiveOff();

    styleText(sizeHint->GetTextProperty(), 16, Colour{240, 240, 240});
    sizeHint->SetMaximumFontSize(16);
    sizeHint->SetLinearFontScaleFactor(2);
    sizeHint->SetNonlinearFontScaleFactor(1);
    renderer->AddViewProp(sizeHint);

    setupPlanScene();
    setupJobScene();
    setupSimulateScene();
    setupPreview();
    setupBrush();
    setupComposeScene();

    emptyHint->SetInput("Open a mesh: File > Open (Ctrl+O), or drop a file here");
    styleText(emptyHint->GetTextProperty(), 20, Colour{235, 238, 242});
    emptyHint->GetTextProperty()->SetJustificationToCentered();
    emptyHint->GetTextProperty()->SetVerticalJustificationToCentered();
    emptyHint->GetPositionCoordinate()->SetCoordinateSystemToNormalizedViewport();
    emptyHint->SetPosition(0.5, 0.5);
    renderer->AddViewProp(emptyHint);
}

void ModelView::Impl::setupPlanScene()
{
    planNormals->ConsistencyOff();
    planNormals->AutoOrientNormalsOff();
    planNormals->SplittingOn();
    planNormals->SetFeatureAngle(40.0);
    planMapper->SetInputConnection(planNormals->GetOutputPort());
    planMapper->SetScalarModeToUseCellFieldData();
    planMapper->SetRelativeCoincidentTopologyPolygonOffsetParameters(2.0, 2.0);
    planActor->SetMapper(planMapper);
    planActor->SetUserTransform(machineFrame);
    vtkProperty* p = planActor->GetProperty();
    p->SetAmbient(0.15);
    p->SetDiffuse(0.80);
    // Little specular: a white sheen would wash out the chart hues the legend names.
    p->SetSpecular(0.10);
    p->SetSpecularPower(20.0);
    p->SetEdgeColor(0.25, 0.25, 0.25);
    planActor->VisibilityOff();
    renderer->AddActor(planActor);
    // A setup's stock, translucent wood, around its target, light blue (as report.html).
    setupStockActor->SetMapper(setupStockMapper);
    setupTargetActor->SetMapper(setupTargetMapper);
    for (vtkActor* a : {setupStockActor.Get(), setupTargetActor.Get()}) {
        a->SetUserTransform(setupPlacement);
        a->VisibilityOff();
        a->GetProperty()->SetAmbient(0.15);
        a->GetProperty()->SetDiffuse(0.8);
        renderer->AddActor(a);
    }
    setupStockActor->GetProperty()->SetColor(0.72, 0.62, 0.48);
    setupStockActor->GetProperty()->SetOpacity(0.28);
    setupTargetActor->GetProperty()->SetColor(0.55, 0.72, 0.90);

    // Saliency heat map: blue (0, flat) through green and yellow to red (1, salient).
    heat->SetHueRange(0.667, 0.0);
    heat->SetSaturationRange(0.85, 0.85);
    heat->SetValueRange(0.95, 0.95);
    heat->SetTableRange(0.0, 1.0);
    heat->SetNumberOfTableValues(256);
    heat->Build();
    heatBar->SetLookupTable(heat);
    heatBar->SetTitle("saliency");
    heatBar->SetNumberOfLabels(3);
    heatBar->SetLabelFormat("%.1f");
    heatBar->SetMaximumWidthInPixels(70);
    heatBar->SetMaximumHeightInPixels(260);
    heatBar->GetPositionCoordinate()->SetCoordinateSystemToNormalizedViewport();
    heatBar->SetPosition(0.90, 0.30);
    heatBar->SetWidth(0.08);
    heatBar->SetHeight(0.45);
    styleText(heatBar->GetTitleTextProperty(), 14, Colour{240, 240, 240});
    styleText(heatBar->GetLabelTextProperty(), 12, Colour{240, 240, 240});
    for (vtkTextProperty* t : {heatBar->GetTitleTextProperty(), heatBar->GetLabelTextProperty()}) {
        t->ItalicOff();
        t->BoldOff();
    }
    // Labels left of the bar, the title well above it: VTK's default puts the top label
    // over the title.
    heatBar->SetTextPositionToPrecedeScalarBar();
    heatBar->SetVerticalTitleSeparation(10);
    heatBar->UnconstrainedFontSizeOn();
    heatBar->VisibilityOff();
    renderer->AddViewProp(heatBar);

    // The rotation axis: a thick light line, unlit so it reads the same from any side;
    // low saturation, so it is never mistaken for a chart colour.
    vtkNew<vtkPolyDataMapper> axisMapper;
    axisMapper->SetInputConnection(axisLine->GetOutputPort());
    axisActor->SetMapper(axisMapper);
    axisActor->GetProperty()->SetColor(1.0, 0.97, 0.86);
    axisActor->GetProperty()->SetLineWidth(3.0);
    axisActor->GetProperty()->LightingOff();
    axisActor->VisibilityOff();
    renderer->AddActor(axisActor);

    // The stock: a faint translucent shell (no caps, so the model inside stays visible
    // from the ends) plus a sparse wireframe with its end circles, both in neutral grey.
    stockSurface->SetResolution(96);
    stockSurface->CappingOff();
    vtkNew<vtkPolyDataMapper> surfaceMapper;
    surfaceMapper->SetInputConnection(stockSurface->GetOutputPort());
    stockSurfaceActor->SetMapper(surfaceMapper);
    stockSurfaceActor->GetProperty()->SetColor(0.85, 0.88, 0.92);
    stockSurfaceActor->GetProperty()->SetOpacity(0.10);
    stockSurfaceActor->GetProperty()->SetSpecular(0.0);
    stockSurfaceActor->SetUserTransform(stockPlacement);
    stockSurfaceActor->VisibilityOff();
    renderer->AddActor(stockSurfaceActor);
    stockWire->SetResolution(24);
    stockWire->CappingOn();
    vtkNew<vtkPolyDataMapper> wireMapper;
    wireMapper->SetInputConnection(stockWire->GetOutputPort());
    stockWireActor->SetMapper(wireMapper);
    stockWireActor->GetProperty()->SetRepresentationToWireframe();
    stockWireActor->GetProperty()->SetColor(0.88, 0.90, 0.94);
    stockWireActor->GetProperty()->SetOpacity(0.35);
    stockWireActor->GetProperty()->LightingOff();
    stockWireActor->SetUserTransform(stockPlacement);
    stockWireActor->VisibilityOff();
    renderer->AddActor(stockWireActor);
}

void ModelView::Impl::setupToolMarker()
{
    // 24 mm tall, 5 mm radius, the tip at the origin pointing down (-Z, the tool axis).
    toolCone->SetHeight(24.0);
    toolCone->SetRadius(5.0);
    toolCone->SetResolution(24);
    toolCone->SetDirection(0.0, 0.0, -1.0);
    toolCone->SetCenter(0.0, 0.0, 12.0);
    vtkNew<vtkPolyDataMapper> mapper;
    mapper->SetInputConnection(toolCone->GetOutputPort());
    toolActor->SetMapper(mapper);
    toolActor->GetProperty()->SetColor(0.95, 0.10, 0.55); // magenta: no operation colour is close
    toolActor->GetProperty()->SetAmbient(0.35);
    toolActor->GetProperty()->SetDiffuse(0.7);
    toolActor->PickableOff();
    toolActor->VisibilityOff();
    renderer->AddActor(toolActor);
}

void ModelView::Impl::applyToolRotation()
{
    double turn = 0.0;
    if (toolShown && job != nullptr && setup >= 0 && static_cast<std::size_t>(setup) < job->setups.size()) {
        const cam::Setup& s = job->setups[static_cast<std::size_t>(setup)];
        // A side setup's work frame is the stock turned by rotX(aDeg) (cam/src/job.cpp): at
        // machine A = a, a stock point sits at rotX(a) p = rotX(a - aDeg) (drawn point).
        if (s.kind == cam::Setup::Kind::Side) turn = toolA - s.aDeg;
    }
    // vtkProp3D applies its orientation after the user transform, about the work origin
    // (on the rotary axis for side setups).
    jobModelActor->SetOrientation(turn, 0.0, 0.0);
    jobStockActor->SetOrientation(turn, 0.0, 0.0);
}

void ModelView::Impl::setupJobScene()
{
    jobModelColours->SetName("Colors");
    jobModelColours->SetNumberOfComponents(3);
    jobNormals->ConsistencyOff();
    jobNormals->AutoOrientNormalsOff();
    jobNormals->SplittingOn();
    jobNormals->SetFeatureAngle(40.0);
    jobModelMapper->SetInputConnection(jobNormals->GetOutputPort());
    jobModelMapper->SetScalarModeToUseCellData();
    jobModelMapper->SetColorModeToDirectScalars();
    jobModelMapper->SetRelativeCoincidentTopologyPolygonOffsetParameters(2.0, 2.0);
    jobModelActor->SetMapper(jobModelMapper);
    jobModelActor->SetUserTransform(jobModelPlacement);
    vtkProperty* p = jobModelActor->GetProperty();
    p->SetAmbient(0.15);
    p->SetDiffuse(0.75);
    p->SetSpecular(0.05);
    p->SetEdgeColor(0.30, 0.30, 0.30);
    jobModelActor->VisibilityOff();
    renderer->AddActor(jobModelActor);

    // Toolpaths: unlit lines, so a colour reads the same from any side and matches the
    // panel's swatch. Cuts and ramps thick, links thin, rapids thin grey dashes.
    for (auto [mapper, actor, width] : {std::tuple{pathMapper.Get(), pathActor.Get(), 1.8},
                                        std::tuple{linkMapper.Get(), linkActor.Get(), 1.0},
                                        std::tuple{rapidMapper.Get(), rapidActor.Get(), 1.2}}) {
        mapper->SetScalarModeToUseCellData();
        mapper->SetColorModeToDirectScalars();
        actor->SetMapper(mapper);
        actor->GetProperty()->LightingOff();
        actor->GetProperty()->SetLineWidth(width);
        actor->VisibilityOff();
        renderer->AddActor(actor);
    }
    rapidMapper->ScalarVisibilityOff();
    rapidActor->GetProperty()->SetColor(0.80, 0.82, 0.86);
    rapidActor->GetProperty()->SetOpacity(0.8);

    jobStockMapper->ScalarVisibilityOff();
    jobStockActor->SetMapper(jobStockMapper);
    jobStockActor->GetProperty()->SetColor(0.88, 0.90, 0.94);
    jobStockActor->GetProperty()->SetOpacity(0.45);
    jobStockActor->GetProperty()->LightingOff();
    jobStockActor->VisibilityOff();
    renderer->AddActor(jobStockActor);

    styleText(jobTitle->GetTextProperty(), 16, Colour{245, 245, 245});
    jobTitle->GetTextProperty()->SetVerticalJustificationToTop();
    jobTitle->GetTextProperty()->BoldOn();
    jobTitle->VisibilityOff();
    renderer->AddViewProp(jobTitle);
    setupToolMarker();
}

void ModelView::Impl::setupSimulateScene()
{
    // The verified part: per-vertex deviation through the diverging map below.
    simPartNormals->ConsistencyOff();
    simPartNormals->AutoOrientNormalsOff();
    simPartNormals->SplittingOff();  // the marching-tetrahedra surface is smooth; keep one value per vertex
    simPartMapper->SetInputConnection(simPartNormals->GetOutputPort());
    simPartMapper->SetScalarModeToUsePointFieldData();
    simPartMapper->SelectColorArray("deviation");
    simPartMapper->SetColorModeToMapScalars();
    simPartMapper->SetLookupTable(deviationColours);
    simPartMapper->UseLookupTableScalarRangeOn();
    simPartMapper->InterpolateScalarsBeforeMappingOn();
    simPartMapper->ScalarVisibilityOn();
    simPartActor->SetMapper(simPartMapper);
    simPartActor->SetUserTransform(simFrame);
    vtkProperty* p = simPartActor->GetProperty();
    p->SetAmbient(0.18);
    p->SetDiffuse(0.78);
    p->SetSpecular(0.08);
    p->SetEdgeColor(0.3, 0.3, 0.3);
    simPartActor->VisibilityOff();
    renderer->AddActor(simPartActor);
    buildDeviationColours(0.1);
    deviationBar->SetLookupTable(deviationColours);
    deviationBar->SetTitle("deviation mm");
    deviationBar->SetNumberOfLabels(5);
    deviationBar->SetLabelFormat("%+.2f");
    deviationBar->SetMaximumWidthInPixels(80);
    deviationBar->SetMaximumHeightInPixels(320);
    deviationBar->GetPositionCoordinate()->SetCoordinateSystemToNormalizedViewport();
    deviationBar->SetPosition(0.88, 0.25);
    deviationBar->SetWidth(0.10);
    deviationBar->SetHeight(0.55);
    styleText(deviationBar->GetTitleTextProperty(), 14, Colour{240, 240, 240});
    styleText(deviationBar->GetLabelTextProperty(), 12, Colour{240, 240, 240});
    for (vtkTextProperty* t : {deviationBar->GetTitleTextProperty(), deviationBar->GetLabelTextProperty()}) {
        t->ItalicOff();
        t->BoldOff();
    }
    deviationBar->SetTextPositionToPrecedeScalarBar();
    deviationBar->SetVerticalTitleSeparation(10);
    deviationBar->UnconstrainedFontSizeOn();
    deviationBar->VisibilityOff();
    renderer->AddViewProp(deviationBar);

    // The playback stock, in the model's clay: material still there.
    simStockNormals->ConsistencyOff();
    simStockNormals->AutoOrientNormalsOff();
    simStockNormals->SplittingOn();
    simStockNormals->SetFeatureAngle(50.0);
    simStockMapper->SetInputConnection(simStockNormals->GetOutputPort());
    simStockMapper->ScalarVisibilityOff();
    simStockActor->SetMapper(simStockMapper);
    simStockActor->SetUserTransform(simFrame);
    simStockActor->GetProperty()->DeepCopy(model->GetProperty());
    simStockActor->VisibilityOff();
    renderer->AddActor(simStockActor);

    // The cutter: steel grey, lit, so it reads as a solid against the clay.
    simToolMapper->ScalarVisibilityOff();
    simToolActor->SetMapper(simToolMapper);
    simToolActor->GetProperty()->SetColor(0.72, 0.75, 0.80);
    simToolActor->GetProperty()->SetAmbient(0.25);
    simToolActor->GetProperty()->SetDiffuse(0.7);
    simToolActor->GetProperty()->SetSpecular(0.5);
    simToolActor->GetProperty()->SetSpecularPower(40.0);
    simToolActor->PickableOff();
    simToolActor->VisibilityOff();
    renderer->AddActor(simToolActor);

    // The finding marker: a yellow ball and an unlit ring round it, visible on red and blue.
    markerSphere->SetRadius(1.2);
    markerSphere->SetThetaResolution(24);
    markerSphere->SetPhiResolution(16);
    vtkNew<vtkPolyDataMapper> markerMapper;
    markerMapper->SetInputConnection(markerSphere->GetOutputPort());
    markerActor->SetMapper(markerMapper);
    markerActor->GetProperty()->SetColor(1.0, 0.88, 0.10);
    markerActor->GetProperty()->SetAmbient(0.4);
    markerActor->VisibilityOff();
    renderer->AddActor(markerActor);
    vtkSphereSource* ring = markerRing.Get();
    ring->SetRadius(3.0);
    ring->SetThetaResolution(32);
    ring->SetPhiResolution(8);
    vtkNew<vtkPolyDataMapper> ringMapper;
    ringMapper->SetInputConnection(ring->GetOutputPort());
    markerRingActor->SetMapper(ringMapper);
    markerRingActor->GetProperty()->SetRepresentationToWireframe();
    markerRingActor->GetProperty()->SetColor(1.0, 0.88, 0.10);
    markerRingActor->GetProperty()->LightingOff();
    markerRingActor->GetProperty()->SetOpacity(0.6);
    markerRingActor->VisibilityOff();
    renderer->AddActor(markerRingActor);

    styleText(simTitle->GetTextProperty(), 16, Colour{245, 245, 245});
    simTitle->GetTextProperty()->SetVerticalJustificationToTop();
    simTitle->GetTextProperty()->BoldOn();
    simTitle->VisibilityOff();
    renderer->AddViewProp(simTitle);
}

void ModelView::Impl::buildDeviationColours(double tolerance)
{
    // Diverging: gouge (< 0) deep red -> light red at -tol, within tolerance pale green
    // through white at 0, leftover (> 0) light blue at +tol -> deep blue.
    const double range = std::max(5.0 * tolerance, 0.5);
    constexpr int n = 257;
    deviationColours->SetNumberOfTableValues(n);
    deviationColours->SetTableRange(-range, range);
    const auto lerp = [](const double* a, const double* b, double t, double* out) {
        for (int i = 0; i < 3; ++i) out[i] = a[i] + (b[i] - a[i]) * std::clamp(t, 0.0, 1.0);
    };
    const double deepRed[3] = {0.62, 0.04, 0.06}, lightRed[3] = {0.96, 0.50, 0.44};
    const double green[3] = {0.55, 0.86, 0.55}, white[3] = {0.96, 0.98, 0.96};
    const double lightBlue[3] = {0.52, 0.70, 0.98}, deepBlue[3] = {0.05, 0.18, 0.70};
    for (int i = 0; i < n; ++i) {
        const double d = -range + 2.0 * range * i / (n - 1);
        double c[3];
        if (d < -tolerance) lerp(deepRed, lightRed, (d + range) / (range - tolerance), c);
        else if (d > tolerance) lerp(lightBlue, deepBlue, (d - tolerance) / (range - tolerance), c);
        else lerp(white, green, std::abs(d) / std::max(tolerance, 1e-9), c);
        deviationColours->SetTableValue(i, c[0], c[1], c[2], 1.0);
    }
    deviationColours->SetBelowRangeColor(deepRed[0], deepRed[1], deepRed[2], 1.0);
    deviationColours->SetAboveRangeColor(deepBlue[0], deepBlue[1], deepBlue[2], 1.0);
    deviationColours->UseBelowRangeColorOn();
    deviationColours->UseAboveRangeColorOn();
    deviationColours->Build();
}

bool ModelView::Impl::updateSimBounds()
{
    const double r = 0.5 * simDiameter;
    double lo[3] = {1e300, 1e300, 1e300}, hi[3] = {-1e300, -1e300, -1e300};
    vtkMatrix4x4* m = simFrame->GetMatrix();
    for (int c = 0; c < 8; ++c) {
        const double p[4] = {(c & 1) ? simLength : 0.0, (c & 2) ? r : -r, (c & 4) ? r : -r, 1.0};
        double q[4];
        m->MultiplyPoint(p, q);
        for (int i = 0; i < 3; ++i) {
            lo[i] = std::min(lo[i], q[i]);
            hi[i] = std::max(hi[i], q[i]);
        }
    }
    bool moved = false;
    for (int i = 0; i < 3; ++i) {
        moved = moved || std::abs(simBounds[2 * i] - lo[i]) > 1.0 || std::abs(simBounds[2 * i + 1] - hi[i]) > 1.0;
        simBounds[2 * i] = lo[i];
        simBounds[2 * i + 1] = hi[i];
    }
    return moved;
}

namespace {

/// Polylines of consecutive moves, cell colours as RGB.
struct LineBuilder {
    vtkNew<vtkPoints> points;
    vtkNew<vtkCellArray> lines;
    vtkNew<vtkUnsignedCharArray> colours;
    std::vector<vtkIdType> open;  ///< the polyline being built
    std::array<unsigned char, 4> openColour{};

    LineBuilder()
    {
        points->SetDataTypeToDouble();
        colours->SetName("Colors");
        colours->SetNumberOfComponents(4);
    }
    vtkIdType point(const core::Vec3& p) { return points->InsertNextPoint(p.x(), p.y(), p.z()); }
    /// Ends the open polyline.
    void close()
    {
        if (open.size() >= 2) {
            lines->InsertNextCell(static_cast<vtkIdType>(open.size()), open.data());
            colours->InsertNextTypedTuple(openColour.data());
        }
        open.clear();
    }
    /// Continues the open polyline from `from` (when it has the same colour and ends there)
    /// or starts a new one.
    void segment(const core::Vec3& from, const core::Vec3& to, std::array<unsigned char, 4> colour, bool continues)
    {
        if (!continues || open.empty() || colour != openColour) {
            close();
            openColour = colour;
            open.push_back(point(from));
        }
        open.push_back(point(to));
    }
    vtkSmartPointer<vtkPolyData> finish()
    {
        close();
        auto data = vtkSmartPointer<vtkPolyData>::New();
        data->SetPoints(points);
        data->SetLines(lines);
        data->GetCellData()->SetScalars(colours);
        return data;
    }
};

/// `c` moved `amount` of the way to the grey level `toward`, with opacity `alpha`.
std::array<unsigned char, 4> mix(core::Rgba c, double toward, double amount, unsigned char alpha = 255)
{
    const auto m = [&](std::uint8_t v) {
        return static_cast<unsigned char>(std::lround(v + (toward - v) * amount));
    };
    return {m(c.r), m(c.g), m(c.b), alpha};
}

} // namespace

void ModelView::Impl::buildSetup(int index)
{
    const cam::Setup& s = job->setups[static_cast<std::size_t>(index)];
    setup = index;

    // Model frame -> work coordinates: p_w = F.R (M (p - c) + (L/2, 0, 0)) + F.o.
    const Eigen::Matrix3d rotation = s.frame.rotation * job->modelToStock;
    const core::Vec3 offset =
        s.frame.apply(core::Vec3(0.5 * jobStock.length, 0, 0) - job->modelToStock * job->modelCentre);
    vtkNew<vtkMatrix4x4> m;
    for (int r = 0; r < 3; ++r) {
        for (int c = 0; c < 3; ++c) m->SetElement(r, c, rotation(r, c));
        m->SetElement(r, 3, offset[r]);
    }
    jobModelPlacement->SetMatrix(m);

    // The setup's charts in clay, the rest in a cool grey: what this setup finishes.
    std::vector<bool> mine;
    for (int id : s.charts) {
        if (id < 0) continue;
        if (static_cast<std::size_t>(id) >= mine.size()) mine.resize(static_cast<std::size_t>(id) + 1, false);
        mine[static_cast<std::size_t>(id)] = true;
    }
    const unsigned char clay[3] = {219, 204, 178}, grey[3] = {128, 134, 144};
    for (vtkIdType f = 0; f < jobModelColours->GetNumberOfTuples(); ++f) {
        const int id = jobFaceChart[static_cast<std::size_t>(f)];
        const bool ours = id >= 0 && static_cast<std::size_t>(id) < mine.size() && mine[static_cast<std::size_t>(id)];
        jobModelColours->SetTypedTuple(f, ours ? clay : grey);
    }
    jobModelColours->Modified();
    jobModelData->Modified();

    // Toolpaths, already in work coordinates.
    LineBuilder paths, links, rapids;
    double lo[3] = {1e300, 1e300, 1e300}, hi[3] = {-1e300, -1e300, -1e300};
    const auto grow = [&](const core::Vec3& p) {
        for (int i = 0; i < 3; ++i) {
            lo[i] = std::min(lo[i], p[i]);
            hi[i] = std::max(hi[i], p[i]);
        }
    };
    for (auto& t : jobLegend) renderer->RemoveViewProp(t);
    jobLegend.clear();
    const auto addLegend = [&](const std::string& text, std::array<unsigned char, 4> c) {
        auto actor = vtkSmartPointer<vtkTextActor>::New();
        actor->SetInput(text.c_str());
        const auto lift = [](unsigned char v) { return static_cast<std::uint8_t>((v + 255) / 2); };
        styleText(actor->GetTextProperty(), 15, Colour{lift(c[0]), lift(c[1]), lift(c[2])});
        actor->GetTextProperty()->ShadowOff();
        actor->GetTextProperty()->SetBackgroundColor(0.10, 0.11, 0.13);
        actor->GetTextProperty()->SetBackgroundOpacity(0.65);
        actor->GetTextProperty()->SetVerticalJustificationToTop();
        renderer->AddViewProp(actor);
        jobLegend.push_back(actor);
    };
    std::size_t rapidCount = 0, linkCount = 0;
    for (std::size_t k = 0; k < s.operations.size(); ++k) {
        const cam::Operation& op = s.operations[k];
        const core::Rgba colour = operationColour(k);
        // The first operation (roughing) is dense and wraps the model: half transparent,
        // so the finishing passes and the model show through it.
        const unsigned char alpha = k == 0 && s.operations.size() > 1 ? 120 : 255;
        const auto cut = mix(colour, 0, 0.0, alpha), ramp = mix(colour, 255, 0.45, alpha),
                   link = mix(colour, 128, 0.55, alpha);
        addLegend(op.name + " (T" + std::to_string(op.tool.id) + ", " + count(op.path.moves.size()) +
                      " moves)",
                  cut);
        const auto& moves = op.path.moves;
        // Moves that turn A (rotary finishing) are drawn where they touch the part: the
        // part stands at the setup's A, the tool point at A = a is at Rx(aDeg - a) there.
        const auto shown = [&](const cam::ToolpathMove& m) -> core::Vec3 {
            if (!std::isfinite(m.a)) return m.to;
            const double t = (s.aDeg - m.a) * std::numbers::pi / 180.0, c = std::cos(t), sn = std::sin(t);
            return {m.to.x(), c * m.to.y() - sn * m.to.z(), sn * m.to.y() + c * m.to.z()};
        };
        bool previousWas[4] = {false, false, false, false};
        for (std::size_t i = 0; i < moves.size(); ++i) {
            grow(shown(moves[i]));
            if (i == 0) continue;  // the first move's start is wherever the tool was
            const core::Vec3 a = shown(moves[i - 1]);
            const core::Vec3 b = shown(moves[i]);
            const cam::MoveKind kind = moves[i].kind;
            const auto kindIndex = static_cast<std::size_t>(kind);
            const bool continues = i >= 2 && previousWas[kindIndex];
            for (bool& w : previousWas) w = false;
            previousWas[kindIndex] = true;
            switch (kind) {
            case cam::MoveKind::Cut: paths.segment(a, b, cut, continues); break;
            case cam::MoveKind::Ramp: paths.segment(a, b, ramp, continues); break;
            case cam::MoveKind::Link:
                links.segment(a, b, link, continues);
                ++linkCount;
                break;
            case cam::MoveKind::Rapid: {
                // Dashes of 2.5 mm with 1.5 mm gaps: VTK's core-profile lines have no stipple.
                ++rapidCount;
                const double length = (b - a).norm();
                if (length <= 0) break;
                const core::Vec3 dir = (b - a) / length;
                for (double t = 0; t < length; t += 4.0) {
                    rapids.close();
                    rapids.segment(a + dir * t, a + dir * std::min(length, t + 2.5), {205, 209, 219, 255}, false);
                }
                rapids.close();
                break;
            }
            }
        }
        // Operations are separate programs' blocks: never join their polylines.
        paths.close();
        links.close();
    }
    if (linkCount > 0) addLegend("thin, dull: links between passes (feed)", {150, 150, 150, 255});
    if (rapidCount > 0) addLegend("dashed grey: rapids (G0)", {205, 209, 219, 255});
    pathMapper->SetInputData(paths.finish());
    linkMapper->SetInputData(links.finish());
    rapidMapper->SetInputData(rapids.finish());

    // The stock's outline in work coordinates: the end circles and 8 lines along it.
    LineBuilder outline;
    const double r = 0.5 * jobStock.diameter, length = jobStock.length;
    constexpr int n = 72;
    constexpr double pi = 3.14159265358979323846;
    for (double x : {0.0, length}) {
        for (int i = 0; i < n; ++i) {
            const double t0 = 2 * pi * i / n, t1 = 2 * pi * (i + 1) / n;
            const core::Vec3 p0 = s.frame.apply({x, r * std::cos(t0), r * std::sin(t0)});
            const core::Vec3 p1 = s.frame.apply({x, r * std::cos(t1), r * std::sin(t1)});
            outline.segment(p0, p1, {0, 0, 0, 255}, i > 0);
            grow(p0);
        }
        outline.close();
    }
    for (int i = 0; i < 8; ++i) {
        const double t = 2 * pi * i / 8;
        outline.segment(s.frame.apply({0, r * std::cos(t), r * std::sin(t)}),
                        s.frame.apply({length, r * std::cos(t), r * std::sin(t)}), {0, 0, 0, 255}, false);
        outline.close();
    }
    jobStockMapper->SetInputData(outline.finish());

    for (int i = 0; i < 3; ++i) {
        jobBounds[2 * i] = lo[i] <= hi[i] ? lo[i] : -1.0;
        jobBounds[2 * i + 1] = lo[i] <= hi[i] ? hi[i] : 1.0;
    }
    jobTitle->SetInput(s.title.c_str());
    jobSizeText = "est. " + fixed(s.estimatedSeconds / 60.0, 1) + " min   work coordinates, stock \u00d8" +
                  fixed(jobStock.diameter, 1) + " x " + fixed(jobStock.length, 1) + " mm";
}

void ModelView::Impl::updatePlanColouring()
{
    if (saliencyColouring) {
        planMapper->SelectColorArray("Scalar");
        planMapper->SetColorModeToMapScalars();
        planMapper->SetLookupTable(heat);
        planMapper->SetScalarRange(0.0, 1.0);
        planMapper->UseLookupTableScalarRangeOff();
    } else {
        planMapper->SelectColorArray("Colors");
        planMapper->SetColorModeToDirectScalars();
    }
    planMapper->ScalarVisibilityOn();
}

void ModelView::Impl::setupOverlay(Kind kind, Colour colour, const char* label)
{
    Overlay& o = overlays[kind];
    o.label = label;
    o.actor->SetMapper(o.mapper);
    vtkProperty* p = o.actor->GetProperty();
    p->SetColor(colour.rf(), colour.gf(), colour.bf());
    if (kind == SelfIntersection) {
        // A tint on lit faces: keep the shading so the shape stays readable under it.
        p->SetAmbient(0.25);
        p->SetDiffuse(0.75);
    } else {
        // Unlit, so the colour in the view is exactly the legend colour from any angle.
        p->LightingOff();
        p->SetLineWidth(3.0);
        p->SetPointSize(9.0);
        if (kind == NonManifoldVertex || kind == Degenerate) {
            p->RenderPointsAsSpheresOn();
            p->LightingOn();
        }
    }
    o.actor->VisibilityOff();
    renderer->AddActor(o.actor);
    // The legend line in the highlight hue lifted halfway to white, on a dark translucent
    // box: saturated red or blue text on dark (or on the light top of the gradient) is
    // hard to read, the lifted tint is not and still names the colour.
    const auto lift = [](std::uint8_t c) { return static_cast<std::uint8_t>((c + 255) / 2); };
    styleText(o.legend->GetTextProperty(), 15, Colour{lift(colour.r), lift(colour.g), lift(colour.b)});
    o.legend->GetTextProperty()->ShadowOff();
    o.legend->GetTextProperty()->SetBackgroundColor(0.10, 0.11, 0.13);
    o.legend->GetTextProperty()->SetBackgroundOpacity(0.65);
    o.legend->GetTextProperty()->SetFrame(0);
    o.legend->GetTextProperty()->SetVerticalJustificationToTop();
    o.legend->VisibilityOff();
    renderer->AddViewProp(o.legend);
}

void ModelView::Impl::updateVisibility()
{
    const bool plan = showingPlan();
    const bool jobShown = showingJob();
    const bool sim = showingSim();
    const bool compose = showingCompose();
    // The model as read is the Model scene's: the simulation draws the part in the stock frame.
    for (Overlay& o : overlays) {
        const bool show = hasModel && !plan && !jobShown && !sim && !compose && problemsVisible && o.count > 0;
        o.actor->SetVisibility(show);
        o.legend->SetVisibility(show);
    }
    model->SetVisibility(hasModel && !plan && !jobShown && !sim && !compose);
    for (ComposeActors& a : composeActors) {
        a.surface->SetVisibility(compose);
        a.joints->SetVisibility(compose);
        a.bones->SetVisibility(compose);
        a.label->SetVisibility(compose);
    }
    const bool highlighted = compose && highlightFigure >= 0 && highlightJointIndex >= 0;
    highlightJoint->SetVisibility(highlighted);
    highlightBones->SetVisibility(highlighted);
    bool composeScalars = false;
    for (const ComposeFigure& f : composeData) composeScalars = composeScalars || !f.scalar.empty();
    composeBar->SetVisibility(compose && composeScalars);
    updateComposePlacementVisibility(compose);

    planActor->SetVisibility(plan && !setupShown);
    for (vtkActor* a : {setupStockActor.Get(), setupTargetActor.Get()}) a->SetVisibility(plan && setupShown);
    // A setup brings its own stock: the plan's cylinder would hide it; the axis stays for sides.
    axisActor->SetVisibility(plan && (!setupShown || setupSide));
    for (vtkActor* a : {stockSurfaceActor.Get(), stockWireActor.Get()}) a->SetVisibility(plan && !setupShown);
    for (vtkActor* a : {jobModelActor.Get(), pathActor.Get(), linkActor.Get(), rapidActor.Get(), jobStockActor.Get()})
        a->SetVisibility(jobShown);
    for (auto& t : jobLegend) t->SetVisibility(jobShown);
    jobTitle->SetVisibility(jobShown);
    toolActor->SetVisibility(toolShown && jobShown); // work coordinates: the toolpath scene's frame
    const bool part = sim && simLayer == SimulationLayer::Part;
    const bool playback = sim && simLayer == SimulationLayer::Playback;
    simPartActor->SetVisibility(part && hasSimPart);
    deviationBar->SetVisibility(part && hasSimPart);
    simStockActor->SetVisibility(playback && hasSimStock);
    simToolActor->SetVisibility(playback && simToolShown);
    markerActor->SetVisibility(sim && markerShown);
    markerRingActor->SetVisibility(sim && markerShown);
    simTitle->SetVisibility(sim);
    heatBar->SetVisibility(plan && saliencyColouring);
    const bool previewOn = previewShown();
    for (vtkActor* a : {previewSurfaceActor.Get(), previewWireActor.Get(), previewAxisActor.Get()})
        a->SetVisibility(previewOn);
    previewLabel->SetVisibility(previewOn);
    brushCursor->SetVisibility(brushing() && cursorShown);
    const std::string simSizeText = "stock \u00d8" + fixed(simDiameter, 1) + " x " + fixed(simLength, 1) + " mm";
    sizeHint->SetText(vtkCornerAnnotation::LowerRight,
                      (compose ? composeSizeText
                       : sim   ? simSizeText
                       : jobShown ? jobSizeText
                       : plan     ? planSizeText
                                  : modelSizeText)
                          .c_str());
    const bool composeShown = compose && !composeData.empty();
    sizeHint->SetVisibility(compose ? composeShown : hasModel || plan || jobShown || sim);
    emptyHint->SetInput(compose ? "Load a character in the Compose panel"
                                : "Open a mesh: File > Open (Ctrl+O), or drop a file here");
    emptyHint->SetVisibility(compose ? !composeShown : !hasModel && !plan && !jobShown && !sim);
    layoutLegend();
}

void ModelView::Impl::layoutLegend()
{
    // Stack the visible legend lines from the top-left corner, in device pixels.
    const double ratio = widget->devicePixelRatioF();
    const double top = widget->height() * ratio - 10.0 * ratio;
    int line = 0;
    for (Overlay& o : overlays) {
        if (!o.legend->GetVisibility()) continue;
        o.legend->SetDisplayPosition(static_cast<int>(10 * ratio), static_cast<int>(top - line * 21 * ratio));
        ++line;
    }
    // The toolpath legend under the setup title.
    jobTitle->SetDisplayPosition(static_cast<int>(10 * ratio), static_cast<int>(top));
    simTitle->SetDisplayPosition(static_cast<int>(10 * ratio), static_cast<int>(top));
    for (std::size_t i = 0; i < jobLegend.size(); ++i)
        jobLegend[i]->SetDisplayPosition(static_cast<int>(10 * ratio),
                                         static_cast<int>(top - (30.0 + 21.0 * static_cast<double>(i)) * ratio));
}

ModelView::ModelView(QWidget* parent) : QWidget(parent), d_(std::make_unique<Impl>())
{
    auto* layout = new QVBoxLayout(this);
    layout->setContentsMargins(0, 0, 0, 0);
    d_->widget = new QVTKOpenGLNativeWidget(this);
    d_->owner = this;
    layout->addWidget(d_->widget);
    d_->setupScene();
    d_->updateVisibility();
}

ModelView::~ModelView() = default;

void ModelView::installDefaultSurfaceFormat()
{
    QSurfaceFormat::setDefaultFormat(QVTKOpenGLNativeWidget::defaultFormat());
}

QString ModelView::vtkVersionText()
{
    return QString::fromLatin1(vtkVersion::GetVTKVersion());
}

void ModelView::setModel(const core::Mesh& mesh, const core::CheckReport& report)
{
    auto surface = toPolyData(mesh);
    d_->normals->SetInputData(surface);
    d_->modelMapper->SetScalarVisibility(!mesh.faceAttr.color.empty());

    auto& o = d_->overlays;
    auto setOverlay = [&](Impl::Kind kind, vtkSmartPointer<vtkPolyData> data, std::size_t n) {
        o[kind].mapper->SetInputData(data);
        o[kind].count = n;
        o[kind].legend->SetInput((std::string(o[kind].label) + ": " + count(n)).c_str());
    };
    setOverlay(Impl::Boundary, edgesToPolyData(mesh, report.boundaryEdges), report.boundaryEdgeCount);
    setOverlay(Impl::NonManifoldEdge, edgesToPolyData(mesh, report.nonManifoldEdges), report.nonManifoldEdgeCount);
    setOverlay(Impl::Inconsistent, edgesToPolyData(mesh, report.inconsistentEdges), report.inconsistentEdgeCount);
    setOverlay(Impl::NonManifoldVertex, verticesToPolyData(mesh, report.nonManifoldVertices),
               report.nonManifoldVertexCount);
    setOverlay(Impl::Degenerate, faceCentresToPolyData(mesh, report.degenerateFaces), report.degenerateFaceCount);
    setOverlay(Impl::SelfIntersection, facesToPolyData(mesh, report.selfIntersectingFaces),
               report.selfIntersectingFaceCount);

    const core::BoundingBox box = mesh.bounds();
    if (box.valid()) {
        d_->bounds[0] = box.min.x(); d_->bounds[1] = box.max.x();
        d_->bounds[2] = box.min.y(); d_->bounds[3] = box.max.y();
        d_->bounds[4] = box.min.z(); d_->bounds[5] = box.max.z();
        const core::Vec3 size = box.size();
        // Units are assumed to be millimetres (Fresa's convention); the check panel says
        // when the size suggests otherwise.
        const std::string text = "X " + fixed(size.x(), 1) + "  Y " + fixed(size.y(), 1) + "  Z " +
                                 fixed(size.z(), 1) + " mm";
        d_->modelSizeText = text;
    }
    d_->hasModel = true;
    d_->previewMesh = std::make_shared<const core::Mesh>(mesh);
    d_->updatePreview();
    d_->updateVisibility();
    setDirection(Direction::Iso);
}

void ModelView::setPlan(const core::Mesh& segmentation, const core::Vec3& centre, const core::Vec3& axis,
                        double stockDiameter, double stockLength)
{
    d_->planNormals->SetInputData(toPolyData(segmentation));
    d_->planNormals->Update();
    d_->planSurface = vtkSmartPointer<vtkPolyData>::New();
    d_->planSurface->DeepCopy(d_->planNormals->GetOutput());
    d_->planSaliency = vtkDoubleArray::SafeDownCast(d_->planSurface->GetCellData()->GetArray("Scalar"));
    d_->planMapper->SetInputData(d_->planSurface);
    d_->planLocator->SetDataSet(d_->planSurface);
    d_->planLocator->BuildLocator();
    d_->brush.reset();
    d_->cursorShown = false;
    d_->stroking = false;
    if (d_->planSaliency != nullptr && segmentation.faceAttr.scalar.size() == segmentation.faceCount() &&
        d_->planSaliency->GetNumberOfTuples() == static_cast<vtkIdType>(segmentation.faceCount())) {
        try {
            d_->brush = std::make_unique<SaliencyBrush>(segmentation, segmentation.faceAttr.scalar);
        } catch (const core::Error&) {
            d_->brush.reset();  // values outside [0, 1]: no brush for this plan
        }
    }
    d_->updatePlanColouring();

    // Drawn in the machine frame (ARCHITECTURE.md): the rotation axis is machine X through
    // the origin, the stock's centre, as the rotary module holds it. The model is moved
    // there by x -> R (x - centre), R the smallest rotation taking the axis onto +X.
    const core::Vec3 a = axis.norm() > 0 ? core::Vec3(axis.normalized()) : core::Vec3::UnitX();
    const Eigen::AngleAxisd turn(Eigen::Quaterniond::FromTwoVectors(a, core::Vec3::UnitX()));
    d_->machineFrame->Identity();
    d_->machineFrame->PostMultiply();
    d_->machineFrame->Translate(-centre.x(), -centre.y(), -centre.z());
    d_->machineFrame->RotateWXYZ(turn.angle() * 180.0 / 3.14159265358979323846, turn.axis().x(), turn.axis().y(),
                                 turn.axis().z());

    // The axis line reaches a little beyond the stock's ends, where the chuck would hold it.
    const double reach = 0.5 * stockLength + 0.12 * std::max(stockLength, stockDiameter);
    d_->axisLine->SetPoint1(-reach, 0, 0);
    d_->axisLine->SetPoint2(reach, 0, 0);

    // vtkCylinderSource stands along +Y about the origin: a quarter turn about Z lays it
    // along +X.
    for (vtkCylinderSource* c : {d_->stockSurface.Get(), d_->stockWire.Get()}) {
        c->SetRadius(0.5 * stockDiameter);
        c->SetHeight(stockLength);
        c->SetCenter(0, 0, 0);
    }
    d_->stockPlacement->Identity();
    d_->stockPlacement->RotateZ(-90.0);

    // Camera bounds: the whole stock and the model in the machine frame.
    const double r = 0.5 * stockDiameter;
    double lo[3] = {-0.5 * stockLength, -r, -r}, hi[3] = {0.5 * stockLength, r, r};
    const Eigen::Matrix3d rotation = turn.toRotationMatrix();
    for (const core::Vec3& v : segmentation.vertices) {
        const core::Vec3 m = rotation * (v - centre);
        for (int i = 0; i < 3; ++i) {
            lo[i] = std::min(lo[i], m[i]);
            hi[i] = std::max(hi[i], m[i]);
        }
    }
    for (int i = 0; i < 3; ++i) {
        d_->planBounds[2 * i] = lo[i];
        d_->planBounds[2 * i + 1] = hi[i];
    }
    d_->planSizeText = "stock Ø" + fixed(stockDiameter, 1) + " x " + fixed(stockLength, 1) + " mm";
    d_->hasPlan = true;
    d_->updateVisibility();
    if (d_->showingPlan()) setDirection(d_->direction);
}

void ModelView::clearPlan()
{
    const int was = d_->shown();
    d_->hasPlan = false;
    d_->setupShown = false;
    d_->planNormals->SetInputData(vtkSmartPointer<vtkPolyData>::New());
    d_->planSurface = vtkSmartPointer<vtkPolyData>::New();
    d_->planSaliency = nullptr;
    d_->planMapper->SetInputData(d_->planSurface);
    d_->brush.reset();
    d_->stroking = false;
    d_->cursorShown = false;
    d_->updateVisibility();
    if (was != d_->shown()) fit();
}

bool ModelView::hasPlan() const { return d_->hasPlan; }

void ModelView::setSetupPreview(const core::Mesh& stock, const core::Mesh& target, bool side, double stockLength)
{
    d_->setupStockMapper->SetInputData(toPolyData(stock));
    d_->setupTargetMapper->SetInputData(toPolyData(target));
    // Side setups: the stock frame runs x over [0, L] on the axis; the plan scene centres it.
    d_->setupPlacement->Identity();
    if (side) d_->setupPlacement->Translate(-0.5 * stockLength, 0, 0);
    d_->setupShown = true;
    d_->setupSide = side;
    d_->updateVisibility();
    d_->queueRender();
}

void ModelView::clearSetupPreview()
{
    if (!d_->setupShown) return;
    d_->setupShown = false;
    d_->setupStockMapper->SetInputData(vtkSmartPointer<vtkPolyData>::New());
    d_->setupTargetMapper->SetInputData(vtkSmartPointer<vtkPolyData>::New());
    d_->updateVisibility();
    d_->queueRender();
}

bool ModelView::setupPreviewShown() const { return d_->setupShown && d_->showingPlan(); }

void ModelView::setJob(std::shared_ptr<const cam::Job> job, const cam::JobPlan& plan)
{
    if (!job || job->setups.empty()) {
        clearJob();
        return;
    }
    d_->job = std::move(job);
    d_->jobStock = plan.stock;
    d_->jobFaceChart.assign(plan.model.faceCount(), -1);
    for (std::size_t f = 0; f < plan.faceChart.size() && f < d_->jobFaceChart.size(); ++f) {
        const int c = plan.faceChart[f];
        if (c >= 0 && static_cast<std::size_t>(c) < plan.charts.size())
            d_->jobFaceChart[f] = plan.charts[static_cast<std::size_t>(c)].id;
    }
    d_->jobModelData = toPolyData(plan.model);
    d_->jobModelColours->SetNumberOfTuples(static_cast<vtkIdType>(plan.model.faceCount()));
    d_->jobModelData->GetCellData()->SetScalars(d_->jobModelColours);
    d_->jobNormals->SetInputData(d_->jobModelData);
    d_->buildSetup(0);
    d_->updateVisibility();
    if (d_->showingJob()) setDirection(d_->direction);
}

void ModelView::setToolMarker(double x, double y, double z, double a)
{
    d_->toolShown = true;
    d_->toolA = a;
    d_->toolActor->SetPosition(x, y, z);
    d_->toolActor->SetVisibility(d_->showingJob());
    d_->applyToolRotation();
    if (d_->showingJob()) d_->render();
}

void ModelView::hideToolMarker()
{
    d_->toolShown = false;
    d_->toolActor->SetVisibility(false);
    d_->applyToolRotation();
    if (d_->showingJob()) d_->render();
}

bool ModelView::toolMarkerVisible() const { return d_->toolShown; }

void ModelView::showSetup(int index)
{
    if (!d_->job || index < 0 || index >= static_cast<int>(d_->job->setups.size())) return;
    d_->buildSetup(index);
    d_->applyToolRotation();
    d_->updateVisibility();
    // Setups differ in frame (an end setup stands the stock up): fit each.
    if (d_->showingJob()) fit();
}

void ModelView::clearJob()
{
    const int was = d_->shown();
    d_->job.reset();
    d_->setup = -1;
    for (auto& t : d_->jobLegend) d_->renderer->RemoveViewProp(t);
    d_->jobLegend.clear();
    d_->jobNormals->SetInputData(vtkSmartPointer<vtkPolyData>::New());
    for (vtkPolyDataMapper* m : {d_->pathMapper.Get(), d_->linkMapper.Get(), d_->rapidMapper.Get(), d_->jobStockMapper.Get()})
        m->SetInputData(vtkSmartPointer<vtkPolyData>::New());
    d_->updateVisibility();
    if (was != d_->shown()) fit();
}

bool ModelView::hasJob() const { return d_->job != nullptr; }

int ModelView::shownSetup() const { return d_->job ? d_->setup : -1; }


void ModelView::setScene(Scene scene)
{
    if (scene == d_->scene) return;
    const int was = d_->shown();
    d_->scene = scene;
    d_->updateVisibility();
    if (was != d_->shown()) fit();  // the scenes have different frames and sizes
    else d_->render();
}

void ModelView::setSaliencyColouring(bool saliency)
{
    d_->saliencyColouring = saliency;
    d_->updatePlanColouring();
    d_->updateVisibility();
    d_->render();
}

void ModelView::clearModel()
{
    d_->hasModel = false;
    d_->previewMesh.reset();
    d_->updatePreview();
    d_->updateVisibility();
    d_->render();
}

void ModelView::setEdgesVisible(bool visible)
{
    d_->model->GetProperty()->SetEdgeVisibility(visible);
    d_->backFaces->SetEdgeVisibility(visible);
    d_->planActor->GetProperty()->SetEdgeVisibility(visible);
    d_->jobModelActor->GetProperty()->SetEdgeVisibility(visible);
    d_->simPartActor->GetProperty()->SetEdgeVisibility(visible);
    d_->simStockActor->GetProperty()->SetEdgeVisibility(visible);
    for (auto& a : d_->composeActors) a.surface->GetProperty()->SetEdgeVisibility(visible);
    d_->render();
}

void ModelView::setProblemsVisible(bool visible)
{
    d_->problemsVisible = visible;
    d_->updateVisibility();
    d_->render();
}

void ModelView::fit()
{
    const int shown = d_->shown();
    if (shown == 0) return;
    // Fit to the model (and the stock), not to the overlays or the text: ResetCamera(bounds).
    double* bounds = shown == 5   ? d_->composeBounds
                     : shown == 4 ? d_->simBounds
                     : shown == 3 ? d_->jobBounds
                     : shown == 2 ? d_->planBounds
                                  : d_->bounds;
    double withStock[6];
    if (shown == 1 && d_->previewShown()) {
        // The model and the stock drawn around it.
        double cylinder[6];
        d_->previewSurfaceActor->GetBounds(cylinder);
        for (int i = 0; i < 3; ++i) {
            withStock[2 * i] = std::min(bounds[2 * i], cylinder[2 * i]);
            withStock[2 * i + 1] = std::max(bounds[2 * i + 1], cylinder[2 * i + 1]);
        }
        bounds = withStock;
    }
    d_->renderer->ResetCamera(bounds);
    d_->renderer->ResetCameraClippingRange(bounds);
    d_->render();
}

void ModelView::setDirection(Direction direction)
{
    d_->direction = direction;
    // The view basis: `up` on screen, `front` from the model towards a viewer standing in
    // front of it, `right` to that viewer's right. Z up: +Z, -Y, +X; Y up: +Y, +Z, +X.
    const bool zUp = d_->upAxis == UpAxis::Z;
    const double up[3] = {0, zUp ? 0.0 : 1.0, zUp ? 1.0 : 0.0};
    const double front[3] = {0, zUp ? -1.0 : 0.0, zUp ? 0.0 : 1.0};
    const double right[3] = {1, 0, 0};
    double toCamera[3];
    double viewUp[3] = {up[0], up[1], up[2]};
    for (int i = 0; i < 3; ++i) {
        switch (direction) {
        case Direction::Front: toCamera[i] = front[i]; break;
        case Direction::Back: toCamera[i] = -front[i]; break;
        case Direction::Right: toCamera[i] = right[i]; break;
        case Direction::Left: toCamera[i] = -right[i]; break;
        // From above, the model's front is at the bottom of the screen (as on a drawing).
        case Direction::Top: toCamera[i] = up[i]; viewUp[i] = -front[i]; break;
        case Direction::Bottom: toCamera[i] = -up[i]; viewUp[i] = front[i]; break;
        case Direction::Iso: toCamera[i] = front[i] + right[i] + up[i]; break;
        }
    }
    vtkCamera* camera = d_->renderer->GetActiveCamera();
    camera->SetFocalPoint(0, 0, 0);
    camera->SetPosition(toCamera);
    camera->SetViewUp(viewUp);
    fit();
}

void ModelView::setUpAxis(UpAxis up)
{
    d_->upAxis = up;
    setDirection(d_->direction);
}

void ModelView::setSimulationStock(double diameter, double length)
{
    const int was = d_->shown();
    d_->simActive = diameter > 0 && length > 0;
    d_->simDiameter = diameter;
    d_->simLength = length;
    d_->updateSimBounds();
    // Marker sizes follow the stock: a few percent of its largest extent.
    const double size = std::max(diameter, length);
    d_->markerSphere->SetRadius(std::max(0.3, 0.02 * size));
    d_->markerRing->SetRadius(std::max(0.7, 0.045 * size));
    d_->updateVisibility();
    if (was != d_->shown() || d_->showingSim()) setDirection(d_->direction);
}

void ModelView::setSimulatedPart(const core::Mesh& part, const std::vector<double>& deviation, double tolerance)
{
    auto data = toPolyData(part);
    vtkNew<vtkDoubleArray> values;
    values->SetName("deviation");
    values->SetNumberOfTuples(data->GetNumberOfPoints());
    for (vtkIdType i = 0; i < data->GetNumberOfPoints(); ++i)
        values->SetValue(i, static_cast<std::size_t>(i) < deviation.size() ? deviation[static_cast<std::size_t>(i)] : 0.0);
    data->GetPointData()->AddArray(values);
    d_->buildDeviationColours(tolerance);
    d_->simPartNormals->SetInputData(data);
    d_->hasSimPart = true;
    d_->updateVisibility();
    d_->queueRender();
}

void ModelView::clearSimulatedPart()
{
    d_->hasSimPart = false;
    d_->simPartNormals->SetInputData(vtkSmartPointer<vtkPolyData>::New());
    d_->updateVisibility();
    d_->queueRender();
}

bool ModelView::hasSimulatedPart() const { return d_->hasSimPart; }

void ModelView::setPlaybackStock(const core::Mesh& stock)
{
    d_->simStockNormals->SetInputData(toPolyData(stock));
    d_->hasSimStock = true;
    d_->updateVisibility();
    d_->queueRender();
}

void ModelView::clearPlaybackStock()
{
    d_->hasSimStock = false;
    d_->simStockNormals->SetInputData(vtkSmartPointer<vtkPolyData>::New());
    d_->updateVisibility();
    d_->queueRender();
}

void ModelView::setSimulationLayer(SimulationLayer layer)
{
    d_->simLayer = layer;
    d_->updateVisibility();
    d_->queueRender();
}

ModelView::SimulationLayer ModelView::simulationLayer() const { return d_->simLayer; }

void ModelView::setSimulationFrame(const Eigen::Isometry3d& stockToView)
{
    vtkNew<vtkMatrix4x4> m;
    const Eigen::Matrix4d a = stockToView.matrix();
    for (int r = 0; r < 4; ++r)
        for (int c = 0; c < 4; ++c) m->SetElement(r, c, a(r, c));
    d_->simFrame->SetMatrix(m);
    d_->placeMarker();
    const bool moved = d_->updateSimBounds();
    if (moved && d_->showingSim()) fit();
    else d_->queueRender();
}

void ModelView::setSimulationTool(const core::Vec3& tip, const cam::SimCutter& cutter, double stickout)
{
    const cam::SimCutter& old = d_->simToolCutter;
    if (old.shape != cutter.shape || old.diameter != cutter.diameter || old.cornerRadius != cutter.cornerRadius ||
        old.fluteLength != cutter.fluteLength || old.shankDiameter != cutter.shankDiameter ||
        d_->simToolStickout != stickout) {
        // Built with the tip at the origin, the axis along +Z.
        const double r = 0.5 * cutter.diameter;
        const double corner = cutter.shape == cam::CutterShape::Ball ? r : cutter.shape == cam::CutterShape::Bull ? cutter.cornerRadius : 0.0;
        const double flutes = std::max(cutter.fluteLength, corner + 1e-3);
        const double top = std::max(stickout, flutes + 1.0);
        vtkNew<vtkAppendPolyData> parts;
        const auto addCylinder = [&](double radius, double z0, double z1) {
            vtkNew<vtkCylinderSource> c;
            c->SetRadius(radius);
            c->SetHeight(z1 - z0);
            c->SetResolution(32);
            c->SetCenter(0.0, 0.5 * (z0 + z1), 0.0);  // along +Y; turned onto +Z below
            c->Update();
            vtkNew<vtkTransform> t;
            t->RotateX(90.0);
            vtkNew<vtkTransformPolyDataFilter> f;
            f->SetTransform(t);
            f->SetInputConnection(c->GetOutputPort());
            f->Update();
            parts->AddInputData(f->GetOutput());
        };
        addCylinder(r, corner, flutes);
        if (corner > 0) {
            // The rounded end: a sphere of the corner radius on the ring of radius r - corner
            // (a ball when r == corner), drawn as spheres around the ring.
            const int n = cutter.shape == cam::CutterShape::Ball ? 1 : 12;
            for (int k = 0; k < n; ++k) {
                vtkNew<vtkSphereSource> s;
                const double t = 2 * std::numbers::pi * k / n, ring = r - corner;
                s->SetCenter(ring * std::cos(t), ring * std::sin(t), corner);
                s->SetRadius(corner);
                s->SetThetaResolution(24);
                s->SetPhiResolution(16);
                s->Update();
                parts->AddInputData(s->GetOutput());
            }
            if (cutter.shape == cam::CutterShape::Bull) addCylinder(r - corner, 0.0, corner);
        }
        addCylinder(0.5 * std::min(cutter.shankDiameter, cutter.diameter * 2.5), flutes, top);
        parts->Update();
        d_->simToolMapper->SetInputData(parts->GetOutput());
        d_->simToolCutter = cutter;
        d_->simToolStickout = stickout;
    }
    d_->simToolActor->SetPosition(tip.x(), tip.y(), tip.z());
    d_->simToolShown = true;
    d_->updateVisibility();
    d_->queueRender();
}

void ModelView::hideSimulationTool()
{
    d_->simToolShown = false;
    d_->updateVisibility();
    d_->queueRender();
}

bool ModelView::simulationToolVisible() const { return d_->simToolShown; }

void ModelView::setFindingMarker(const core::Vec3& stockPoint)
{
    d_->markerPoint = stockPoint;
    d_->markerShown = true;
    d_->placeMarker();
    d_->updateVisibility();
    d_->queueRender();
}

void ModelView::hideFindingMarker()
{
    d_->markerShown = false;
    d_->updateVisibility();
    d_->queueRender();
}

bool ModelView::findingMarkerVisible() const { return d_->markerShown; }

void ModelView::setSimulationTitle(const std::string& title)
{
    d_->simTitle->SetInput(title.c_str());
    if (d_->showingSim()) d_->queueRender();
}

void ModelView::clearSimulation()
{
    const int was = d_->shown();
    d_->simActive = false;
    d_->hasSimPart = false;
    d_->hasSimStock = false;
    d_->simToolShown = false;
    d_->markerShown = false;
    d_->simPartNormals->SetInputData(vtkSmartPointer<vtkPolyData>::New());
    d_->simStockNormals->SetInputData(vtkSmartPointer<vtkPolyData>::New());
    d_->simFrame->Identity();
    d_->simTitle->SetInput("");
    d_->updateVisibility();
    if (was != d_->shown()) fit();
    else d_->queueRender();
}

bool ModelView::hasSimulation() const { return d_->simActive; }

// --- The stock preview --------------------------------------------------------------------

void ModelView::Impl::setupPreview()
{
    // As the Plan scene's stock, a touch stronger: here it is the subject.
    previewSurface->SetResolution(96);
    previewSurface->CappingOn();
    vtkNew<vtkPolyDataMapper> surfaceMapper;
    surfaceMapper->SetInputConnection(previewSurface->GetOutputPort());
    previewSurfaceActor->SetMapper(surfaceMapper);
    previewSurfaceActor->GetProperty()->SetColor(0.80, 0.86, 0.95);
    previewSurfaceActor->GetProperty()->SetOpacity(0.22);
    previewSurfaceActor->GetProperty()->SetSpecular(0.0);
    previewSurfaceActor->SetUserTransform(previewPlacement);
    previewSurfaceActor->VisibilityOff();
    renderer->AddActor(previewSurfaceActor);
    previewWire->SetResolution(24);
    previewWire->CappingOn();
    vtkNew<vtkPolyDataMapper> wireMapper;
    wireMapper->SetInputConnection(previewWire->GetOutputPort());
    previewWireActor->SetMapper(wireMapper);
    previewWireActor->GetProperty()->SetRepresentationToWireframe();
    previewWireActor->GetProperty()->SetColor(0.90, 0.93, 0.98);
    previewWireActor->GetProperty()->SetOpacity(0.45);
    previewWireActor->GetProperty()->LightingOff();
    previewWireActor->SetUserTransform(previewPlacement);
    previewWireActor->VisibilityOff();
    renderer->AddActor(previewWireActor);
    vtkNew<vtkPolyDataMapper> axisMapper;
    axisMapper->SetInputConnection(previewAxisLine->GetOutputPort());
    previewAxisActor->SetMapper(axisMapper);
    previewAxisActor->GetProperty()->SetColor(1.0, 0.97, 0.86);
    previewAxisActor->GetProperty()->SetLineWidth(3.0);
    previewAxisActor->GetProperty()->LightingOff();
    previewAxisActor->VisibilityOff();
    renderer->AddActor(previewAxisActor);
    styleText(previewLabel->GetTextProperty(), 15, Colour{240, 242, 246});
    previewLabel->GetTextProperty()->ShadowOff();
    previewLabel->GetTextProperty()->SetBackgroundColor(0.10, 0.11, 0.13);
    previewLabel->GetTextProperty()->SetBackgroundOpacity(0.6);
    previewLabel->GetTextProperty()->SetJustificationToRight();
    previewLabel->GetTextProperty()->SetVerticalJustificationToTop();
    previewLabel->GetPositionCoordinate()->SetCoordinateSystemToNormalizedViewport();
    previewLabel->SetPosition(0.985, 0.975);
    previewLabel->VisibilityOff();
    renderer->AddViewProp(previewLabel);
}

void ModelView::Impl::updatePreview()
{
    previewFit.reset();
    if (!preview || !previewMesh) return;
    try {
        previewFit = previewStock(*previewMesh, *preview);
    } catch (const core::Error&) {
        return;  // no faces, zero size: nothing to draw around
    }
    const StockPreviewFit& f = *previewFit;
    for (vtkCylinderSource* c : {previewSurface.Get(), previewWire.Get()}) {
        c->SetRadius(0.5 * f.diameter);
        c->SetHeight(f.length);
        c->SetCenter(0, 0, 0);
    }
    // vtkCylinderSource stands along +Y: turn +Y onto the axis, then move to the centre.
    const Eigen::AngleAxisd turn(Eigen::Quaterniond::FromTwoVectors(core::Vec3::UnitY(), f.axis));
    previewPlacement->Identity();
    previewPlacement->PostMultiply();
    previewPlacement->RotateWXYZ(turn.angle() * 180.0 / std::numbers::pi, turn.axis().x(), turn.axis().y(),
                                 turn.axis().z());
    previewPlacement->Translate(f.centre.x(), f.centre.y(), f.centre.z());
    const double reach = 0.5 * f.length + 0.12 * std::max(f.length, f.diameter);
    const core::Vec3 a = f.centre - reach * f.axis, b = f.centre + reach * f.axis;
    previewAxisLine->SetPoint1(a.x(), a.y(), a.z());
    previewAxisLine->SetPoint2(b.x(), b.y(), b.z());
    previewLabel->SetInput(f.label.c_str());
    previewLabel->GetTextProperty()->SetColor(f.fit.fits ? 0.94 : 1.0, f.fit.fits ? 0.95 : 0.62, f.fit.fits ? 0.96 : 0.55);
}

void ModelView::setStockPreview(const StockPreview& preview)
{
    const bool before = d_->previewShown();
    d_->preview = preview;
    d_->updatePreview();
    d_->updateVisibility();
    if (d_->previewShown() && !before) fit();
    else d_->queueRender();
}

void ModelView::clearStockPreview()
{
    d_->preview.reset();
    d_->updatePreview();
    d_->updateVisibility();
    d_->queueRender();
}

std::optional<StockPreviewFit> ModelView::stockPreviewFit() const { return d_->previewFit; }

bool ModelView::stockPreviewShown() const { return d_->previewShown() && d_->previewSurfaceActor->GetVisibility(); }

std::array<double, 6> ModelView::stockPreviewBounds() const
{
    std::array<double, 6> b{};
    d_->previewSurface->Update();
    d_->previewSurfaceActor->GetBounds(b.data());
    return b;
}

std::string ModelView::stockPreviewLabel() const
{
    const char* text = d_->previewLabel->GetInput();
    return d_->previewFit && text != nullptr ? std::string(text) : std::string();
}

// --- The saliency brush ------------------------------------------------------------------

void ModelView::Impl::setupBrush()
{
    brushSphere->SetThetaResolution(24);
    brushSphere->SetPhiResolution(12);
    brushSphere->SetRadius(brushRadius);
    vtkNew<vtkPolyDataMapper> mapper;
    mapper->SetInputConnection(brushSphere->GetOutputPort());
    brushCursor->SetMapper(mapper);
    brushCursor->GetProperty()->SetRepresentationToWireframe();
    brushCursor->GetProperty()->SetColor(1.0, 1.0, 1.0);
    brushCursor->GetProperty()->SetOpacity(0.7);
    brushCursor->GetProperty()->LightingOff();
    brushCursor->SetUserTransform(machineFrame);  // placed in the segmentation mesh's frame
    brushCursor->PickableOff();
    brushCursor->VisibilityOff();
    renderer->AddActor(brushCursor);

    picker->SetTolerance(0.0);
    picker->PickFromListOn();
    picker->AddPickList(planActor);
    picker->AddLocator(planLocator);

    // Ahead of the trackball style (priority 0): while brushing, the left button paints.
    mouse->SetCallback(&Impl::onMouse);
    mouse->SetClientData(this);
    vtkRenderWindowInteractor* i = window->GetInteractor();
    for (unsigned long e : {vtkCommand::LeftButtonPressEvent, vtkCommand::MouseMoveEvent, vtkCommand::LeftButtonReleaseEvent})
        i->AddObserver(e, mouse, 1.0);
}

void ModelView::Impl::onMouse(vtkObject* caller, unsigned long event, void* self, void*)
{
    auto* d = static_cast<Impl*>(self);
    d->mouse->SetAbortFlag(0);
    auto* interactor = vtkRenderWindowInteractor::SafeDownCast(caller);
    if (interactor == nullptr) return;
    if (!d->brushing()) {
        d->stroking = false;
        return;
    }
    const int* p = interactor->GetEventPosition();
    const bool erase = d->brushErase || interactor->GetShiftKey() != 0;
    if (event == vtkCommand::LeftButtonPressEvent) {
        d->stroking = true;
        d->owner->brushAtPixel(p[0], p[1], erase);
        d->mouse->SetAbortFlag(1);
    } else if (event == vtkCommand::LeftButtonReleaseEvent) {
        if (!d->stroking) return;
        d->stroking = false;
        d->mouse->SetAbortFlag(1);
    } else if (event == vtkCommand::MouseMoveEvent) {
        if (d->stroking) {
            d->owner->brushAtPixel(p[0], p[1], erase);
            d->mouse->SetAbortFlag(1);
        } else {
            // Hovering: the cursor follows the surface; the style may still zoom or pan.
            const auto at = d->owner->pickPlanPoint(p[0], p[1]);
            d->cursorShown = at.has_value();
            if (at) d->brushSphere->SetCenter(at->x(), at->y(), at->z());
            d->brushCursor->SetVisibility(d->brushing() && d->cursorShown);
            d->queueRender();
        }
    }
}

SaliencyBrush* ModelView::saliencyBrush() const { return d_->brush.get(); }

void ModelView::setBrushActive(bool on)
{
    d_->brushOn = on;
    d_->stroking = false;
    if (on && !d_->saliencyColouring) setSaliencyColouring(true);
    d_->updateVisibility();
    d_->queueRender();
}

bool ModelView::brushActive() const { return d_->brushOn; }

void ModelView::setBrushRadius(double radiusMm)
{
    if (!(radiusMm > 0.0) || !std::isfinite(radiusMm)) return;
    d_->brushRadius = radiusMm;
    d_->brushSphere->SetRadius(radiusMm);
    d_->queueRender();
}

double ModelView::brushRadius() const { return d_->brushRadius; }

void ModelView::setBrushErasing(bool erasing) { d_->brushErase = erasing; }

std::size_t ModelView::brushAt(const core::Vec3& modelPoint, bool erase)
{
    if (!d_->brush) return 0;
    SaliencyBrush& b = *d_->brush;
    const std::size_t changed = erase ? b.erase(modelPoint, d_->brushRadius) : b.paint(modelPoint, d_->brushRadius);
    if (d_->planSaliency != nullptr && !b.lastChanged().empty()) {
        for (const std::uint32_t f : b.lastChanged()) d_->planSaliency->SetValue(static_cast<vtkIdType>(f), b.values()[f]);
        d_->planSaliency->Modified();
        d_->planSurface->Modified();
    }
    d_->brushSphere->SetCenter(modelPoint.x(), modelPoint.y(), modelPoint.z());
    d_->cursorShown = true;
    d_->updateVisibility();
    d_->queueRender();
    Q_EMIT brushPainted(b.paintedCount(), b.faceCount());
    return changed;
}

std::optional<core::Vec3> ModelView::pickPlanPoint(int x, int y)
{
    if (!d_->showingPlan() || d_->planSurface == nullptr || d_->planSurface->GetNumberOfCells() == 0) return std::nullopt;
    if (d_->picker->Pick(x, y, 0.0, d_->renderer) == 0 || d_->picker->GetCellId() < 0) return std::nullopt;
    const double* m = d_->picker->GetMapperPosition();  // the data's own frame: the segmentation mesh's
    return core::Vec3(m[0], m[1], m[2]);
}

std::optional<std::size_t> ModelView::brushAtPixel(int x, int y, bool erase)
{
    const auto at = pickPlanPoint(x, y);
    if (!at) return std::nullopt;
    return brushAt(*at, erase);
}

void ModelView::clearBrush()
{
    if (!d_->brush) return;
    SaliencyBrush& b = *d_->brush;
    b.clear();
    if (d_->planSaliency != nullptr && !b.lastChanged().empty()) {
        for (const std::uint32_t f : b.lastChanged()) d_->planSaliency->SetValue(static_cast<vtkIdType>(f), b.values()[f]);
        d_->planSaliency->Modified();
        d_->planSurface->Modified();
    }
    d_->queueRender();
    Q_EMIT brushPainted(0, b.faceCount());
}

// --- The Compose scene -------------------------------------------------------------------

void ModelView::Impl::setupComposeScene()
{
    // Skeletons in an overlay layer with the main camera: always on top of the surfaces.
    window->SetNumberOfLayers(std::max(2, window->GetNumberOfLayers()));
    overlay->SetLayer(1);
    overlay->SetActiveCamera(renderer->GetActiveCamera());
    overlay->InteractiveOff();
    window->AddRenderer(overlay);

    // Select values (seed Fig. 4.6): 0 (discarded) slate blue -> 1 (kept) the model's clay.
    selectColours->SetNumberOfTableValues(256);
    for (int i = 0; i < 256; ++i) {
        const double t = i / 255.0;
        selectColours->SetTableValue(i, 0.32 + t * (0.86 - 0.32), 0.42 + t * (0.80 - 0.42), 0.72 + t * (0.70 - 0.72),
                                     1.0);
    }
    selectColours->SetTableRange(0.0, 1.0);
    composeBar->SetLookupTable(selectColours);
    composeBar->SetTitle("select value");
    composeBar->SetNumberOfLabels(3);
    composeBar->SetLabelFormat("%.1f");
    composeBar->SetMaximumWidthInPixels(70);
    composeBar->SetMaximumHeightInPixels(260);
    composeBar->GetPositionCoordinate()->SetCoordinateSystemToNormalizedViewport();
    composeBar->SetPosition(0.90, 0.30);
    composeBar->SetWidth(0.08);
    composeBar->SetHeight(0.45);
    composeBar->VisibilityOff();
    renderer->AddViewProp(composeBar);

    highlightJoint->SetMapper(highlightJointMapper);
    vtkProperty* hj = highlightJoint->GetProperty();
    hj->SetColor(1.0, 0.85, 0.10);
    hj->SetPointSize(17.0);
    hj->RenderPointsAsSpheresOn();
    highlightJoint->VisibilityOff();
    highlightJoint->PickableOff();
    overlay->AddActor(highlightJoint);
    highlightBones->SetMapper(highlightBoneMapper);
    vtkProperty* hb = highlightBones->GetProperty();
    hb->SetColor(1.0, 0.85, 0.10);
    hb->SetLineWidth(4.0);
    hb->LightingOff();
    highlightBones->VisibilityOff();
    highlightBones->PickableOff();
    overlay->AddActor(highlightBones);

    // A click (not a drag) on the GL widget picks the nearest joint: ModelView::eventFilter
    // watches the Qt mouse events (the camera style still gets them all).
    widget->installEventFilter(owner);
    setupComposePlacement();
}

bool ModelView::eventFilter(QObject* watched, QEvent* event)
{
    if (watched != d_->widget || !d_->showingCompose() || d_->composeData.empty()) return QWidget::eventFilter(watched, event);
    if (event->type() != QEvent::MouseButtonPress && event->type() != QEvent::MouseButtonRelease)
        return QWidget::eventFilter(watched, event);
    const auto* mouse = static_cast<QMouseEvent*>(event);
    if (mouse->button() != Qt::LeftButton) return QWidget::eventFilter(watched, event);
    const QPoint at = mouse->pos();
    if (event->type() == QEvent::MouseButtonPress) {
        d_->pressed = true;
        d_->pressX = at.x();
        d_->pressY = at.y();
    } else if (d_->pressed) {
        d_->pressed = false;
        if (std::abs(at.x() - d_->pressX) <= 4 && std::abs(at.y() - d_->pressY) <= 4) {  // else a drag: the camera's
            // Qt pixels from the top left -> VTK display pixels from the bottom left.
            const double ratio = d_->widget->devicePixelRatioF();
            const int x = static_cast<int>(std::lround(at.x() * ratio));
            const int y = static_cast<int>(std::lround((d_->widget->height() - 1 - at.y()) * ratio));
            if (const auto hit = pickComposeJoint(x, y)) Q_EMIT composeJointPicked(hit->first, hit->second);
        }
    }
    return QWidget::eventFilter(watched, event);  // never consumed: the camera still turns
}

namespace {

/// Points (one vertex cell each) and lines from each joint to its parent.
vtkSmartPointer<vtkPolyData> skeletonPoints(const std::vector<core::Vec3>& joints, const std::vector<int>& only = {})
{
    vtkNew<vtkPoints> points;
    vtkNew<vtkCellArray> verts;
    const auto add = [&](std::size_t j) {
        const vtkIdType id = points->InsertNextPoint(joints[j].x(), joints[j].y(), joints[j].z());
        verts->InsertNextCell(1, &id);
    };
    if (only.empty())
        for (std::size_t j = 0; j < joints.size(); ++j) add(j);
    else
        for (const int j : only) add(static_cast<std::size_t>(j));
    auto data = vtkSmartPointer<vtkPolyData>::New();
    data->SetPoints(points);
    data->SetVerts(verts);
    return data;
}

/// Bones of the joints with keep[j] (all when empty): a line from each to its parent.
vtkSmartPointer<vtkPolyData> skeletonBones(const std::vector<core::Vec3>& joints, const std::vector<int>& parents,
                                           const std::vector<char>& keep = {})
{
    vtkNew<vtkPoints> points;
    for (const core::Vec3& p : joints) points->InsertNextPoint(p.x(), p.y(), p.z());
    vtkNew<vtkCellArray> lines;
    for (std::size_t j = 0; j < joints.size() && j < parents.size(); ++j) {
        const int parent = parents[j];
        if (parent < 0 || static_cast<std::size_t>(parent) >= joints.size()) continue;
        if (!keep.empty() && !keep[j]) continue;
        const vtkIdType ids[2] = {static_cast<vtkIdType>(parent), static_cast<vtkIdType>(j)};
        lines->InsertNextCell(2, ids);
    }
    auto data = vtkSmartPointer<vtkPolyData>::New();
    data->SetPoints(points);
    data->SetLines(lines);
    return data;
}

} // namespace

void ModelView::Impl::buildCompose()
{
    for (ComposeActors& a : composeActors) {
        renderer->RemoveActor(a.surface);
        overlay->RemoveActor(a.joints);
        overlay->RemoveActor(a.bones);
        overlay->RemoveViewProp(a.label);
    }
    composeActors.clear();
    vtkLookupTable* colours = composeColouring == ComposeColouring::Select ? selectColours.Get() : heat.Get();
    composeBar->SetLookupTable(colours);

    core::BoundingBox all;
    double nextMin = 0.0;
    double largest = 0.0;
    std::vector<core::BoundingBox> boxes;
    for (const ComposeFigure& f : composeData) {
        core::BoundingBox box = f.mesh.bounds();
        for (const core::Vec3& j : f.joints) box.extend(j);
        if (!box.valid()) box.extend(core::Vec3::Zero());
        boxes.push_back(box);
        largest = std::max(largest, box.size().maxCoeff());
    }
    const double gap = 0.2 * (largest > 0 ? largest : 1.0);
    for (std::size_t i = 0; i < composeData.size(); ++i) {
        const ComposeFigure& f = composeData[i];
        ComposeActors a;
        a.offset = i == 0 ? 0.0 : nextMin - boxes[i].min.x();
        nextMin = boxes[i].max.x() + a.offset + gap;
        all.extend(boxes[i].min + core::Vec3(a.offset, 0, 0));
        all.extend(boxes[i].max + core::Vec3(a.offset, 0, 0));

        auto surface = toPolyData(f.mesh);
        vtkNew<vtkUnsignedCharArray> rgba;
        rgba->SetName("ComposeColours");
        rgba->SetNumberOfComponents(4);
        rgba->SetNumberOfTuples(static_cast<vtkIdType>(f.mesh.vertexCount()));
        for (std::size_t v = 0; v < f.mesh.vertexCount(); ++v) {
            double c[3] = {0.86, 0.80, 0.70};
            if (v < f.scalar.size()) colours->GetColor(std::clamp(f.scalar[v], 0.0, 1.0), c);
            const double alpha = v < f.opacity.size() ? std::clamp(f.opacity[v], 0.0, 1.0) : 1.0;
            const unsigned char t[4] = {static_cast<unsigned char>(std::lround(255 * c[0])),
                                        static_cast<unsigned char>(std::lround(255 * c[1])),
                                        static_cast<unsigned char>(std::lround(255 * c[2])),
                                        static_cast<unsigned char>(std::lround(255 * alpha))};
            rgba->SetTypedTuple(static_cast<vtkIdType>(v), t);
        }
        surface->GetPointData()->AddArray(rgba);
        vtkNew<vtkPolyDataNormals> n;
        n->SetInputData(surface);
        n->ConsistencyOff();
        n->AutoOrientNormalsOff();
        n->SplittingOff();
        n->Update();
        vtkNew<vtkPolyDataMapper> mapper;
        auto shaded = vtkSmartPointer<vtkPolyData>::New();
        shaded->ShallowCopy(n->GetOutput());
        mapper->SetInputData(shaded);
        mapper->SetScalarModeToUsePointFieldData();
        mapper->SelectColorArray("ComposeColours");
        mapper->SetColorModeToDirectScalars();
        mapper->ScalarVisibilityOn();
        a.surface = vtkSmartPointer<vtkActor>::New();
        a.surface->SetMapper(mapper);
        vtkProperty* p = a.surface->GetProperty();
        p->SetAmbient(0.12);
        p->SetDiffuse(0.85);
        p->SetSpecular(0.15);
        p->SetSpecularPower(25.0);
        p->SetEdgeColor(0.42, 0.39, 0.35);
        p->SetEdgeVisibility(model->GetProperty()->GetEdgeVisibility());
        a.surface->SetPosition(a.offset, 0, 0);
        renderer->AddActor(a.surface);

        vtkNew<vtkPolyDataMapper> jointMapper;
        jointMapper->SetInputData(skeletonPoints(f.joints));
        a.joints = vtkSmartPointer<vtkActor>::New();
        a.joints->SetMapper(jointMapper);
        a.joints->GetProperty()->SetColor(0.25, 0.85, 1.0);
        a.joints->GetProperty()->SetPointSize(9.0);
        a.joints->GetProperty()->RenderPointsAsSpheresOn();
        a.joints->SetPosition(a.offset, 0, 0);
        a.joints->PickableOff();
        overlay->AddActor(a.joints);
        vtkNew<vtkPolyDataMapper> boneMapper;
        boneMapper->SetInputData(skeletonBones(f.joints, f.parents));
        a.bones = vtkSmartPointer<vtkActor>::New();
        a.bones->SetMapper(boneMapper);
        a.bones->GetProperty()->SetColor(0.85, 0.95, 1.0);
        a.bones->GetProperty()->SetLineWidth(2.0);
        a.bones->GetProperty()->LightingOff();
        a.bones->SetPosition(a.offset, 0, 0);
        a.bones->PickableOff();
        overlay->AddActor(a.bones);

        a.label = vtkSmartPointer<vtkBillboardTextActor3D>::New();
        a.label->SetInput(f.label.c_str());
        const core::Vec3 top = boxes[i].centre();
        a.label->SetPosition(top.x() + a.offset, top.y(), top.z());
        a.label->SetDisplayOffset(0, 0);
        styleText(a.label->GetTextProperty(), 16, Colour{240, 240, 240});
        a.label->GetTextProperty()->SetJustificationToCentered();
        a.label->GetTextProperty()->SetBackgroundColor(0.10, 0.11, 0.13);
        a.label->GetTextProperty()->SetBackgroundOpacity(0.55);
        overlay->AddViewProp(a.label);
        composeActors.push_back(a);
    }
    if (all.valid()) {
        for (int k = 0; k < 3; ++k) {
            composeBounds[2 * k] = all.min[k];
            composeBounds[2 * k + 1] = all.max[k];
        }
        const core::Vec3 size = all.size();
        composeSizeText = std::to_string(composeData.size()) + (composeData.size() == 1 ? " character" : " characters") +
                          "   X " + fixed(size.x(), 2) + "  Y " + fixed(size.y(), 2) + "  Z " + fixed(size.z(), 2);
    }
    buildComposeHighlight();
}

void ModelView::Impl::buildComposeHighlight()
{
    if (highlightFigure < 0 || static_cast<std::size_t>(highlightFigure) >= composeData.size() ||
        highlightJointIndex < 0 ||
        static_cast<std::size_t>(highlightJointIndex) >= composeData[std::size_t(highlightFigure)].joints.size()) {
        highlightFigure = highlightJointIndex = -1;
        return;
    }
    const ComposeFigure& f = composeData[static_cast<std::size_t>(highlightFigure)];
    // The subtree of the joint: its bones (to the parent) move with it.
    std::vector<char> keep(f.joints.size(), 0);
    for (std::size_t j = 0; j < f.joints.size(); ++j) {
        int k = static_cast<int>(j);
        for (std::size_t steps = 0; k >= 0 && steps <= f.joints.size(); ++steps) {
            if (k == highlightJointIndex) {
                keep[j] = 1;
                break;
            }
            k = static_cast<std::size_t>(k) < f.parents.size() ? f.parents[static_cast<std::size_t>(k)] : -1;
        }
    }
    keep[static_cast<std::size_t>(highlightJointIndex)] = 0;  // its own bone goes to the parent, outside the part
    highlightJointMapper->SetInputData(skeletonPoints(f.joints, {highlightJointIndex}));
    highlightBoneMapper->SetInputData(skeletonBones(f.joints, f.parents, keep));
    const double offset = composeActors[static_cast<std::size_t>(highlightFigure)].offset;
    highlightJoint->SetPosition(offset, 0, 0);
    highlightBones->SetPosition(offset, 0, 0);
}

void ModelView::setComposeFigures(std::vector<ComposeFigure> figures, bool refit)
{
    const int was = d_->shown();
    d_->composeData = std::move(figures);
    d_->buildCompose();
    if (d_->placementFigure >= static_cast<int>(d_->composeData.size())) d_->placementFigure = -1;
    if (d_->placementFigure >= 0) {  // the receiver's view offset may have changed
        d_->applyComposePlacement();
        d_->placeComposeGizmo();
    }
    d_->updateVisibility();
    if (d_->showingCompose() && (refit || was != d_->shown())) fit();
    else d_->render();
}

void ModelView::clearCompose() { setComposeFigures({}, true); }

bool ModelView::hasCompose() const { return !d_->composeData.empty(); }

int ModelView::composeFigureCount() const { return static_cast<int>(d_->composeData.size()); }

void ModelView::setComposeColouring(ComposeColouring colouring, const std::string& title)
{
    d_->composeBar->SetTitle(title.c_str());
    if (colouring != d_->composeColouring) {
        d_->composeColouring = colouring;
        d_->buildCompose();
    }
    d_->updateVisibility();
    d_->render();
}

void ModelView::setComposeHighlight(int figure, int joint)
{
    d_->highlightFigure = figure;
    d_->highlightJointIndex = joint;
    d_->buildComposeHighlight();
    d_->updateVisibility();
    d_->render();
}

std::optional<std::pair<int, int>> ModelView::composeJointPixel(int figure, int joint)
{
    if (figure < 0 || static_cast<std::size_t>(figure) >= d_->composeData.size()) return std::nullopt;
    const ComposeFigure& f = d_->composeData[static_cast<std::size_t>(figure)];
    if (joint < 0 || static_cast<std::size_t>(joint) >= f.joints.size()) return std::nullopt;
    const core::Vec3& p = f.joints[static_cast<std::size_t>(joint)];
    d_->renderer->SetWorldPoint(p.x() + d_->composeActors[static_cast<std::size_t>(figure)].offset, p.y(), p.z(), 1.0);
    d_->renderer->WorldToDisplay();
    const double* q = d_->renderer->GetDisplayPoint();
    return std::pair<int, int>{static_cast<int>(std::lround(q[0])), static_cast<int>(std::lround(q[1]))};
}

std::optional<std::pair<int, int>> ModelView::pickComposeJoint(int x, int y)
{
    if (!d_->showingCompose()) return std::nullopt;
    std::optional<std::pair<int, int>> best;
    double bestDistance = 14.0 * d_->widget->devicePixelRatioF();
    for (std::size_t f = 0; f < d_->composeData.size(); ++f)
        for (std::size_t j = 0; j < d_->composeData[f].joints.size(); ++j) {
            const auto at = composeJointPixel(static_cast<int>(f), static_cast<int>(j));
            const double distance = std::hypot(at->first - x, at->second - y);
            if (distance < bestDistance) {
                bestDistance = distance;
                best = std::pair<int, int>{static_cast<int>(f), static_cast<int>(j)};
            }
        }
    return best;
}

// --- The replace part's placement (Compose scene) ----------------------------------------

namespace {

vtkSmartPointer<vtkMatrix4x4> toVtkMatrix(const Eigen::Matrix4d& m)
{
    auto out = vtkSmartPointer<vtkMatrix4x4>::New();
    for (int r = 0; r < 4; ++r)
        for (int c = 0; c < 4; ++c) out->SetElement(r, c, m(r, c));
    return out;
}

Eigen::Matrix4d fromVtkMatrix(vtkMatrix4x4* m)
{
    Eigen::Matrix4d out;
    for (int r = 0; r < 4; ++r)
        for (int c = 0; c < 4; ++c) out(r, c) = m->GetElement(r, c);
    return out;
}

Eigen::Matrix4d offsetMatrix(double x)
{
    Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
    m(0, 3) = x;
    return m;
}

} // namespace

void ModelView::Impl::setupComposePlacement()
{
    placementSurface->SetMapper(placementSurfaceMapper);
    vtkProperty* p = placementSurface->GetProperty();
    p->SetColor(0.96, 0.60, 0.28);  // the incoming part: orange, apart from the clay / select colours
    p->SetOpacity(0.92);
    p->SetAmbient(0.15);
    p->SetDiffuse(0.85);
    p->SetSpecular(0.2);
    placementSurface->PickableOff();
    placementSurface->VisibilityOff();
    renderer->AddActor(placementSurface);
    placementBones->SetMapper(placementBoneMapper);
    placementBones->GetProperty()->SetColor(1.0, 0.78, 0.45);
    placementBones->GetProperty()->SetLineWidth(2.5);
    placementBones->GetProperty()->SetPointSize(8.0);
    placementBones->GetProperty()->RenderPointsAsSpheresOn();
    placementBones->GetProperty()->LightingOff();
    placementBones->PickableOff();
    placementBones->VisibilityOff();
    overlay->AddActor(placementBones);

    placementBox->SetPlaceFactor(1.0);
    placementBox->HandlesOn();
    placementBox->GetOutlineProperty()->SetColor(1.0, 0.60, 0.15);
    placementBox->GetOutlineProperty()->SetLineWidth(2.0);
    placementBox->GetSelectedOutlineProperty()->SetColor(1.0, 0.90, 0.30);
    placementBox->GetFaceProperty()->SetOpacity(0.0);
    placementBox->GetSelectedFaceProperty()->SetColor(1.0, 0.85, 0.3);
    placementBox->GetSelectedFaceProperty()->SetOpacity(0.12);
    placementWidget->SetInteractor(window->GetInteractor());
    placementWidget->SetRepresentation(placementBox);
    placementWidget->SetDefaultRenderer(renderer);
    placementWidget->SetCurrentRenderer(renderer);
    // Moving single faces would scale along one axis; a placement scales uniformly.
    placementWidget->SetMoveFacesEnabled(0);
    placementWidget->SetPriority(1.0);  // before the camera style
    placementCallback->SetClientData(this);
    placementCallback->SetCallback([](vtkObject*, unsigned long event, void* client, void*) {
        static_cast<Impl*>(client)->onComposePlacementInteraction(event == vtkCommand::EndInteractionEvent);
    });
    placementWidget->AddObserver(vtkCommand::InteractionEvent, placementCallback);
    placementWidget->AddObserver(vtkCommand::EndInteractionEvent, placementCallback);
}

double ModelView::Impl::placementOffset() const
{
    return placementFigure >= 0 && static_cast<std::size_t>(placementFigure) < composeActors.size()
               ? composeActors[static_cast<std::size_t>(placementFigure)].offset
               : 0.0;
}

void ModelView::Impl::applyComposePlacement()
{
    const auto m = toVtkMatrix(offsetMatrix(placementOffset()) * placementTransform);
    placementSurface->SetUserMatrix(m);
    placementBones->SetUserMatrix(m);
}

void ModelView::Impl::placeComposeGizmo()
{
    core::BoundingBox box;
    for (const core::Vec3& v : placementPart.mesh.vertices) box.extend(core::Vec3((placementTransform * v.homogeneous()).head<3>()));
    if (!box.valid()) return;
    const double pad = 0.03 * std::max(box.size().maxCoeff(), 1e-9);
    const double offset = placementOffset();
    double bounds[6] = {box.min.x() - pad + offset, box.max.x() + pad + offset, box.min.y() - pad,
                        box.max.y() + pad,          box.min.z() - pad,          box.max.z() + pad};
    placementBox->PlaceWidget(bounds);
    placementStart = placementTransform;
}

void ModelView::Impl::onComposePlacementInteraction(bool finished)
{
    if (placementFigure < 0) return;
    vtkNew<vtkTransform> t;
    placementBox->GetTransform(t);
    // The box's transform acts on the view's coordinates (the figure's offset included).
    const Eigen::Matrix4d off = offsetMatrix(placementOffset());
    placementTransform = offsetMatrix(-placementOffset()) * fromVtkMatrix(t->GetMatrix()) * off * placementStart;
    applyComposePlacement();
    render();
    const Eigen::Matrix4d now = placementTransform;
    Q_EMIT owner->composePlacementMoved(now, finished);
}

void ModelView::Impl::updateComposePlacementVisibility(bool compose)
{
    const bool show = compose && placementFigure >= 0 && !placementPart.mesh.empty();
    placementSurface->SetVisibility(show);
    placementBones->SetVisibility(show);
    if (show != placementWidgetOn) {
        placementWidgetOn = show;
        placementWidget->SetEnabled(show ? 1 : 0);
    }
}

void ModelView::setComposePlacement(int figure, ComposePlacementPart part)
{
    if (figure < 0 || static_cast<std::size_t>(figure) >= d_->composeData.size() || part.mesh.empty()) {
        clearComposePlacement();
        return;
    }
    d_->placementFigure = figure;
    d_->placementPart = std::move(part);
    d_->placementTransform = d_->placementPart.transform;
    auto surface = toPolyData(d_->placementPart.mesh);
    vtkNew<vtkPolyDataNormals> n;
    n->SetInputData(surface);
    n->ConsistencyOff();
    n->AutoOrientNormalsOff();
    n->SplittingOff();
    n->Update();
    auto shaded = vtkSmartPointer<vtkPolyData>::New();
    shaded->ShallowCopy(n->GetOutput());
    d_->placementSurfaceMapper->SetInputData(shaded);
    d_->placementSurfaceMapper->ScalarVisibilityOff();
    auto bones = skeletonBones(d_->placementPart.joints, d_->placementPart.parents);
    vtkNew<vtkCellArray> verts;
    for (vtkIdType i = 0; i < bones->GetNumberOfPoints(); ++i) verts->InsertNextCell(1, &i);
    bones->SetVerts(verts);
    d_->placementBoneMapper->SetInputData(bones);
    d_->applyComposePlacement();
    d_->updateVisibility();  // enables the gizmo first: PlaceWidget needs its renderer
    d_->placeComposeGizmo();
    d_->render();
}

void ModelView::setComposePlacementTransform(const Eigen::Matrix4d& transform)
{
    if (d_->placementFigure < 0) return;
    d_->placementTransform = transform;
    d_->placementPart.transform = transform;
    d_->applyComposePlacement();
    d_->placeComposeGizmo();
    d_->render();
}

void ModelView::clearComposePlacement()
{
    d_->placementFigure = -1;
    d_->placementPart = {};
    d_->placementTransform = d_->placementStart = Eigen::Matrix4d::Identity();
    d_->updateVisibility();
    d_->render();
}

bool ModelView::hasComposePlacement() const { return d_->placementFigure >= 0; }

Eigen::Matrix4d ModelView::composePlacementTransform() const { return d_->placementTransform; }

std::vector<core::Vec3> ModelView::composePlacementVertices() const
{
    std::vector<core::Vec3> out;
    if (d_->placementFigure < 0) return out;
    out.reserve(d_->placementPart.mesh.vertexCount());
    for (const core::Vec3& v : d_->placementPart.mesh.vertices)
        out.emplace_back((d_->placementTransform * v.homogeneous()).head<3>());
    return out;
}

void ModelView::dragComposePlacement(const Eigen::Matrix4d& delta, bool finished)
{
    if (d_->placementFigure < 0) return;
    vtkNew<vtkTransform> t;
    d_->placementBox->GetTransform(t);
    const Eigen::Matrix4d off = offsetMatrix(d_->placementOffset());
    const Eigen::Matrix4d box = off * delta * offsetMatrix(-d_->placementOffset()) * fromVtkMatrix(t->GetMatrix());
    vtkNew<vtkTransform> moved;
    moved->SetMatrix(toVtkMatrix(box));
    d_->placementBox->SetTransform(moved);
    d_->onComposePlacementInteraction(finished);
}

std::optional<std::pair<int, int>> ModelView::composePlacementPixel()
{
    if (d_->placementFigure < 0 || !d_->showingCompose()) return std::nullopt;
    const double* b = d_->placementBox->GetBounds();
    d_->renderer->SetWorldPoint(0.5 * (b[0] + b[1]), 0.5 * (b[2] + b[3]), 0.5 * (b[4] + b[5]), 1.0);
    d_->renderer->WorldToDisplay();
    const double* q = d_->renderer->GetDisplayPoint();
    return std::pair<int, int>{static_cast<int>(std::lround(q[0])), static_cast<int>(std::lround(q[1]))};
}

QImage ModelView::grabView()
{
    d_->render();
    return d_->widget->grabFramebuffer();
}

void ModelView::resizeEvent(QResizeEvent* event)
{
    QWidget::resizeEvent(event);
    d_->layoutLegend();
}

} // namespace fresa::app
