// SPDX-License-Identifier: GPL-3.0-or-later
#include "gui/main_window.hpp"

#include "cli/cli.hpp"

#include "gui/check_panel.hpp"
#include "gui/compose_panel.hpp"
#include "gui/job_panel.hpp"
#include "gui/machine_panel.hpp"
#include "gui/model_view.hpp"
#include "gui/param_undo.hpp"
#include "gui/plan_panel.hpp"
#include "gui/progress_widget.hpp"
#include "gui/saliency_brush.hpp"
#include "gui/simulate_panel.hpp"
#include "gui/staged_folder.hpp"
#include "gui/text_format.hpp"

#include <QAction>
#include <QActionGroup>
#include <QApplication>
#include <QCloseEvent>
#include <QDockWidget>
#include <QDragEnterEvent>
#include <QDropEvent>
#include <QFileDialog>
#include <QFileInfo>
#include <QLabel>
#include <QMenuBar>
#include <QMessageBox>
#include <QMimeData>
#include <QPainter>
#include <QSettings>
#include <QStatusBar>
#include <QToolBar>
#include <QUndoStack>
#include <QUrl>

#include <unistd.h>

#include "fresa/core/check.hpp"
#include "fresa/core/error.hpp"
#include "fresa/core/hash.hpp"
#include "fresa/machine/profile.hpp"
#include "fresa/machine/tool_library.hpp"

namespace fresa::app {
namespace {

constexpr int maxRecentFiles = 10;
const char* const recentKey = "recentFiles";

QString firstDroppedMesh(const QMimeData* mime)
{
    if (mime == nullptr || !mime->hasUrls()) return {};
    for (const QUrl& url : mime->urls()) {
        if (!url.isLocalFile()) continue;
        const QString path = url.toLocalFile();
        const QString suffix = QFileInfo(path).suffix().toLower();
        if (MainWindow::meshSuffixes().contains(suffix) || MainWindow::characterSuffixes().contains(suffix) ||
            suffix == QLatin1String("fresa"))
            return path;
    }
    return {};
}

/// machine::resourcesDir(), or "" with the reason in `error`.
std::filesystem::path findResources(std::string& error)
{
    try {
        return machine::resourcesDir();
    } catch (const core::Error& e) {
        error = e.what();
        return {};
    }
}

constexpr int planPanelId = 1;
constexpr int jobPanelId = 2;

bool isProjectFile(const QString& path) { return QFileInfo(path).suffix().toLower() == QLatin1String("fresa"); }

/// The fingerprint of a plan: the sha256 of its plan.json without the model's file name and
/// hash (a project moves with its model; the content decides).
std::string planFingerprint(const PlanOutcome& outcome)
{
    return core::sha256Hex(cam::planJson(outcome.plan, outcome.params, cam::PlanSource{}));
}

/// The same for a job: job.json without file names (programs, model, plan folder).
std::string jobFingerprint(const JobOutcome& outcome)
{
    cam::JobPlan plan = outcome.plan;
    plan.source.clear();
    plan.sourceSha256.clear();
    plan.planSha256.clear();
    plan.planDir.clear();
    return core::sha256Hex(cam::jobJson(outcome.job, plan, outcome.request.params, outcome.request.dialect, {}));
}

} // namespace

const char* MainWindow::workspaceName(Workspace workspace)
{
    switch (workspace) {
    case Workspace::Compose: return "compose";
    case Workspace::Model: return "model";
    case Workspace::Plan: return "plan";
    case Workspace::Toolpaths: return "toolpaths";
    case Workspace::Simulate: return "simulate";
    case Workspace::Machine: return "machine";
    }
    return "model";
}

std::optional<MainWindow::Workspace> MainWindow::workspaceFromName(const std::string& name)
{
    for (int i = 0; i < workspaceCount; ++i) {
        const auto w = static_cast<Workspace>(i);
        if (name == workspaceName(w)) return w;
    }
    return std::nullopt;
}

const QStringList& MainWindow::meshSuffixes()
{
    static const QStringList suffixes{QStringLiteral("stl"), QStringLiteral("obj"), QStringLiteral("ply"),
                                      QStringLiteral("off"), QStringLiteral("3mf")};
    return suffixes;
}

const QStringList& MainWindow::characterSuffixes()
{
    static const QStringList suffixes{QStringLiteral("gltf"), QStringLiteral("glb"), QStringLiteral("fbx"),
                                      QStringLiteral("x"), QStringLiteral("dae")};
    return suffixes;
}

bool MainWindow::isCharacterFile(const QString& path) { return characterSuffixes().contains(QFileInfo(path).suffix().toLower()); }

MainWindow::MainWindow(bool interactive, QWidget* parent)
    : QMainWindow(parent), interactive_(interactive), view_(new ModelView(this)), panel_(new CheckPanel(this)),
      dock_(new QDockWidget(tr("Mesh check"), this)), planPanel_(new PlanPanel(this)),
      planDock_(new QDockWidget(tr("Plan"), this)), jobPanel_(new JobPanel(findResources(resourcesError_), this)),
      jobDock_(new QDockWidget(tr("Toolpaths"), this)), simulatePanel_(new SimulatePanel(view_, this)),
      simulateDock_(new QDockWidget(tr("Simulate"), this)), machinePanel_(new MachinePanel(interactive, this)),
      machineDock_(new QDockWidget(tr("Machine"), this)), composePanel_(new ComposePanel(view_, this)),
      composeDock_(new QDockWidget(tr("Compose"), this)), progress_(new ProgressWidget(this)), statusFile_(new QLabel(this)),
      undo_(new QUndoStack(this))
{
    setWindowTitle(QStringLiteral("Fresa[*]"));
    setCentralWidget(view_);
    setAcceptDrops(true);

    dock_->setObjectName(QStringLiteral("meshCheckDock"));
    dock_->setWidget(panel_);
    dock_->setAllowedAreas(Qt::LeftDockWidgetArea | Qt::RightDockWidgetArea);
    addDockWidget(Qt::RightDockWidgetArea, dock_);
    dock_->setMinimumWidth(300);
    resizeDocks({dock_}, {410}, Qt::Horizontal);

    planDock_->setObjectName(QStringLiteral("planDock"));
    planDock_->setWidget(planPanel_);
    planDock_->setAllowedAreas(Qt::LeftDockWidgetArea | Qt::RightDockWidgetArea);
    addDockWidget(Qt::RightDockWidgetArea, planDock_);
    planDock_->setMinimumWidth(300);
    tabifyDockWidget(dock_, planDock_);
    jobDock_->setObjectName(QStringLiteral("toolpathsDock"));
    jobDock_->setWidget(jobPanel_);
    jobDock_->setAllowedAreas(Qt::LeftDockWidgetArea | Qt::RightDockWidgetArea);
    addDockWidget(Qt::RightDockWidgetArea, jobDock_);
    jobDock_->setMinimumWidth(300);
    tabifyDockWidget(planDock_, jobDock_);
    simulateDock_->setObjectName(QStringLiteral("simulateDock"));
    simulateDock_->setWidget(simulatePanel_);
    simulateDock_->setAllowedAreas(Qt::LeftDockWidgetArea | Qt::RightDockWidgetArea);
    addDockWidget(Qt::RightDockWidgetArea, simulateDock_);
    simulateDock_->setMinimumWidth(300);
    tabifyDockWidget(jobDock_, simulateDock_);
    machineDock_->setObjectName(QStringLiteral("machineDock"));
    machineDock_->setWidget(machinePanel_);
    machineDock_->setAllowedAreas(Qt::LeftDockWidgetArea | Qt::RightDockWidgetArea);
    addDockWidget(Qt::RightDockWidgetArea, machineDock_);
    machineDock_->setMinimumWidth(360);
    tabifyDockWidget(simulateDock_, machineDock_);
    composeDock_->setObjectName(QStringLiteral("composeDock"));
    composeDock_->setWidget(composePanel_);
    composeDock_->setAllowedAreas(Qt::LeftDockWidgetArea | Qt::RightDockWidgetArea);
    addDockWidget(Qt::RightDockWidgetArea, composeDock_);
    composeDock_->setMinimumWidth(320);
    tabifyDockWidget(machineDock_, composeDock_);
    dock_->raise();
    // The raised dock is the workspace: its scene is the one the 3D view draws.
    connect(dock_, &QDockWidget::visibilityChanged, this, [this](bool visible) {
        if (!visible) return;
        view_->setScene(ModelView::Scene::Model);
        workspaceShown(Workspace::Model);
    });
    connect(planDock_, &QDockWidget::visibilityChanged, this, [this](bool visible) {
        if (!visible) return;
        view_->setScene(ModelView::Scene::Plan);
        workspaceShown(Workspace::Plan);
    });
    connect(jobDock_, &QDockWidget::visibilityChanged, this, [this](bool visible) {
        if (!visible) return;
        view_->setScene(ModelView::Scene::Toolpaths);
        workspaceShown(Workspace::Toolpaths);
    });
    connect(simulateDock_, &QDockWidget::visibilityChanged, this, [this](bool visible) {
        if (!visible) return;
        view_->setScene(ModelView::Scene::Simulate);
        workspaceShown(Workspace::Simulate);
    });
    connect(machineDock_, &QDockWidget::visibilityChanged, this, [this](bool visible) {
        if (visible) workspaceShown(Workspace::Machine);
    });
    connect(composeDock_, &QDockWidget::visibilityChanged, this, [this](bool visible) {
        if (!visible) return;
        view_->setScene(ModelView::Scene::Compose);
        workspaceShown(Workspace::Compose);
    });
    // Compose: its long steps in the status bar, its errors as dialogs, its fabrication mesh
    // into the Plan workspace.
    connect(composePanel_, &ComposePanel::progressStarted, this,
            [this](std::shared_ptr<QtProgress> progress, const QString& what) { progress_->track(std::move(progress), what); });
    connect(composePanel_, &ComposePanel::progressEnded, progress_, &ProgressWidget::finish);
    const auto composeError = [this](const QString& title) {
        return [this, title](const QString& message) {
            statusBar()->showMessage(title, 8000);
            if (interactive_) QMessageBox::critical(this, title, message);
        };
    };
    connect(composePanel_, &ComposePanel::loadFailed, this, composeError(tr("Cannot load the character")));
    connect(composePanel_, &ComposePanel::composeFailed, this, composeError(tr("Composition failed")));
    connect(composePanel_, &ComposePanel::sendFailed, this, composeError(tr("Cannot make the fabrication mesh")));
    connect(composePanel_, &ComposePanel::queueFailed, this,
            [this](const QString& message) { statusBar()->showMessage(message, 8000); });
    connect(composePanel_, &ComposePanel::sendToPlanReady, this,
            [this](std::shared_ptr<const core::Mesh> mesh, const QString& name) { showComposedModel(*mesh, name); });
    // The Simulate workspace's verification shows its progress (and Cancel) in the status bar.
    connect(simulatePanel_, &SimulatePanel::progressStarted, this,
            [this](std::shared_ptr<QtProgress> progress, const QString& what) { progress_->track(std::move(progress), what); });
    connect(simulatePanel_, &SimulatePanel::progressEnded, progress_, &ProgressWidget::finish);
    const auto simulationError = [this](const QString& title, const QString& message) {
        statusBar()->showMessage(title, 8000);
        if (interactive_) QMessageBox::critical(this, title, message);
    };
    connect(simulatePanel_, &SimulatePanel::prepareFailed, this, [simulationError](const QString& message) {
        simulationError(tr("Cannot simulate the job"), message);
    });
    connect(simulatePanel_, &SimulatePanel::verifyFailed, this, [simulationError](const QString& message) {
        simulationError(tr("Verification failed"), message);
    });
    connect(simulatePanel_, &SimulatePanel::verified, this, [this] {  // a new result to save
        resultsChanged_ = true;
        updateModified();
    });
    // Every parameter change is an undo step (merged while one value is typed or stepped).
    planPanel_->watch([this](const std::vector<ParamChange>& changes) { pushEdit(planPanelId, changes); });
    jobPanel_->watch([this](const std::vector<ParamChange>& changes) { pushEdit(jobPanelId, changes); });
    connect(undo_, &QUndoStack::cleanChanged, this, &MainWindow::updateModified);
    // The Compose workspace's placement edits (the replace gizmo) are Edit > Undo steps too.
    composePanel_->setUndoStack(undo_);
    // Model workspace: the units of a file that has none, the stock drawn around the model.
    connect(panel_, &CheckPanel::unitsChosen, this, [this](double k, core::Unit) { applyUnits(k); });
    connect(planPanel_, &PlanPanel::stockPreviewChanged, this,
            [this] { if (model_) view_->setStockPreview(planPanel_->stockPreview()); });
    // Plan workspace: the saliency brush paints in the view; Apply writes the file and re-plans.
    connect(planPanel_, &PlanPanel::brushToggled, view_, &ModelView::setBrushActive);
    connect(planPanel_, &PlanPanel::brushRadiusChanged, view_, &ModelView::setBrushRadius);
    connect(planPanel_, &PlanPanel::brushEraseToggled, view_, &ModelView::setBrushErasing);
    connect(planPanel_, &PlanPanel::brushClearRequested, view_, &ModelView::clearBrush);
    connect(view_, &ModelView::brushPainted, planPanel_, &PlanPanel::setBrushPainted);
    connect(planPanel_, &PlanPanel::brushApplyRequested, this, [this] {
        if (SaliencyBrush* brush = view_->saliencyBrush()) planPanel_->applySaliency(brush->values());
    });
    connect(planPanel_, &PlanPanel::planRequested, this, &MainWindow::startPlan);
    connect(jobPanel_, &JobPanel::jobRequested, this, &MainWindow::startJob);
    connect(jobPanel_, &JobPanel::exportRequested, this, &MainWindow::showExportDialog);
    connect(jobPanel_, &JobPanel::setupSelected, view_, &ModelView::showSetup);
    connect(&jobWorker_, &JobWorker::finished, this, &MainWindow::onJobFinished);
    connect(&jobWorker_, &JobWorker::failed, this, &MainWindow::onJobFailed);
    connect(&jobWorker_, &JobWorker::cancelled, this, &MainWindow::onJobCancelled);
    connect(planPanel_, &PlanPanel::colouringChanged, view_, &ModelView::setSaliencyColouring);
    // The live tool position of the Machine workspace, drawn in the 3D view.
    connect(machinePanel_, &MachinePanel::toolPosition, view_, &ModelView::setToolMarker);
    connect(machinePanel_, &MachinePanel::linkChanged, view_, [this](bool connected) {
        if (!connected) view_->hideToolMarker();
    });
    connect(&planWorker_, &PlanWorker::finished, this, &MainWindow::onPlanFinished);
    // Plan workspace: the setups' stock and target (A.3.5), on demand, stepping through them.
    connect(planPanel_, &PlanPanel::fabricationRequested, this, &MainWindow::startFabrication);
    connect(planPanel_, &PlanPanel::setupPreviewSelected, this, &MainWindow::showSetupPreview);
    connect(&setupWorker_, &SetupSequenceWorker::finished, this,
            [this](const std::shared_ptr<SetupSequenceOutcome>& outcome) {
                progress_->finish();
                if (outcome->planId != planId_) return;  // of an earlier plan
                fabrication_ = outcome;
                planPanel_->showFabrication(*outcome);
                statusBar()->showMessage(tr("%n setup(s) with their stock and target", nullptr,
                                            static_cast<int>(outcome->fabrication.setups.size())),
                                         8000);
                Q_EMIT fabricationShown();
            });
    connect(&setupWorker_, &SetupSequenceWorker::failed, this, [this](const QString& message) {
        progress_->finish();
        planPanel_->clearFabrication(tr("Failed: %1").arg(message));
        planPanel_->setFabricationRunning(false);
        statusBar()->showMessage(tr("Computing the setups failed"), 8000);
        if (interactive_) QMessageBox::critical(this, tr("Cannot compute the setups"), message);
    });
    connect(&setupWorker_, &SetupSequenceWorker::cancelled, this, [this] {
        progress_->finish();
        planPanel_->clearFabrication(tr("Cancelled."));
        planPanel_->setFabricationRunning(false);
    });
    connect(&planWorker_, &PlanWorker::failed, this, &MainWindow::onPlanFailed);
    connect(&planWorker_, &PlanWorker::cancelled, this, &MainWindow::onPlanCancelled);

    statusBar()->addWidget(statusFile_, 1);
    statusBar()->addPermanentWidget(progress_);
    statusFile_->setText(tr("No model"));

    createActions();

    connect(&loader_, &MeshLoader::loaded, this, &MainWindow::onLoaded);
    connect(&loader_, &MeshLoader::failed, this, &MainWindow::onFailed);
    connect(&loader_, &MeshLoader::cancelled, this, &MainWindow::onCancelled);

    if (interactive_) {
        QSettings settings;
        restoreGeometry(settings.value(QStringLiteral("mainWindow/geometry")).toByteArray());
        restoreState(settings.value(QStringLiteral("mainWindow/state")).toByteArray());
        edgesAction_->setChecked(settings.value(QStringLiteral("view/showEdges"), false).toBool());
        problemsAction_->setChecked(settings.value(QStringLiteral("view/showProblems"), true).toBool());
        yUpAction_->setChecked(settings.value(QStringLiteral("view/yUp"), false).toBool());
    }
}

MainWindow::~MainWindow()
{
    // The undo stack is a child, deleted by ~QWidget after this body: its destructor emits
    // cleanChanged, which must not reach this half-destroyed window.
    undo_->disconnect(this);
}

void MainWindow::createActions()
{
    QMenu* file = menuBar()->addMenu(tr("&File"));
    QAction* open = file->addAction(tr("&Open…"), this, &MainWindow::showOpenDialog);
    open->setShortcut(QKeySequence::Open);
    open->setStatusTip(tr("Open a mesh (STL, OBJ, PLY, OFF, 3MF) or a Fresa project (.fresa)"));
    recentMenu_ = file->addMenu(tr("Open &Recent"));
    connect(recentMenu_, &QMenu::aboutToShow, this, &MainWindow::rebuildRecentMenu);
    rebuildRecentMenu();
    file->addSeparator();
    QAction* save = file->addAction(tr("&Save Project"), this, &MainWindow::saveOrAsk);
    save->setShortcut(QKeySequence::Save);
    QAction* saveAs = file->addAction(tr("Save Project &As…"), this, &MainWindow::showSaveDialog);
    saveAs->setShortcut(QKeySequence::SaveAs);
    file->addSeparator();
    exportAction_ = file->addAction(tr("&Export Job Folder…"), this, &MainWindow::showExportDialog);
    exportAction_->setShortcut(QKeySequence(QStringLiteral("Ctrl+Shift+E")));
    exportAction_->setEnabled(false);
    file->addSeparator();
    QAction* quit = file->addAction(tr("&Quit"), this, &QWidget::close);
    quit->setShortcut(QKeySequence::Quit);

    QMenu* edit = menuBar()->addMenu(tr("&Edit"));
    QAction* undoAction = undo_->createUndoAction(this, tr("&Undo"));
    undoAction->setShortcut(QKeySequence::Undo);
    QAction* redoAction = undo_->createRedoAction(this, tr("&Redo"));
    redoAction->setShortcuts({QKeySequence::Redo, QKeySequence(QStringLiteral("Ctrl+Y"))});
    edit->addAction(undoAction);
    edit->addAction(redoAction);

    // The mode bar: the workspaces in flow order, as Fusion 360's workspace switcher and
    // PrusaSlicer's tabs; Alt+1..Alt+N.
    modeBar_ = addToolBar(tr("Workspaces"));
    modeBar_->setObjectName(QStringLiteral("workspaceBar"));
    modeBar_->setMovable(false);
    modeBar_->setToolButtonStyle(Qt::ToolButtonTextOnly);
    auto* modes = new QActionGroup(this);
    modes->setExclusive(true);
    const char* const modeTitles[workspaceCount] = {"Compose", "Model", "Plan", "Toolpaths", "Simulate", "Machine"};
    const char* const modeTips[workspaceCount] = {
        "Remove, detach and replace parts of rigged characters, then send the figurine to the plan",
        "Open a model, check it and see it in its stock",
        "Choose the rotation axis, segment the model into charts and order the setups",
        "Make the roughing, finishing and rotary toolpaths and export the job folder",
        "Simulate the whole job on the stock, play it back, and compare the result with the model",
        "Connect to the controller, jog, and stream the job"};
    for (int i = 0; i < workspaceCount; ++i) {
        if (i > 0) {
            auto* arrow = new QLabel(QStringLiteral("›"), modeBar_);
            arrow->setEnabled(false);
            modeBar_->addWidget(arrow);
        }
        const auto w = static_cast<Workspace>(i);
        QAction* a = modeBar_->addAction(tr(modeTitles[i]), this, [this, w] { setWorkspace(w); });
        a->setCheckable(true);
        a->setObjectName(QStringLiteral("workspace-%1").arg(QLatin1String(workspaceName(w))));
        a->setShortcut(QKeySequence(QStringLiteral("Alt+%1").arg(i + 1)));
        a->setToolTip(tr("%1 (Alt+%2): %3").arg(tr(modeTitles[i])).arg(i + 1).arg(tr(modeTips[i])));
        modes->addAction(a);
        modeActions_[static_cast<std::size_t>(i)] = a;
    }
    modeActions_[static_cast<std::size_t>(Workspace::Model)]->setChecked(true);

    QMenu* view = menuBar()->addMenu(tr("&View"));
    QAction* fit = view->addAction(tr("&Fit"), view_, &ModelView::fit);
    fit->setShortcut(Qt::Key_F);
    view->addSeparator();
    struct Preset {
        const char* name;
        ModelView::Direction direction;
        QKeySequence key;
    };
    // Numpad-style keys (1 front, 3 right, 7 top, Ctrl for the opposite side) as in
    // Blender and FreeCAD, so users of either feel at home.
    const Preset presets[] = {
        {"Fr&ont", ModelView::Direction::Front, QKeySequence(Qt::Key_1)},
        {"&Back", ModelView::Direction::Back, QKeySequence(QStringLiteral("Ctrl+1"))},
        {"&Right", ModelView::Direction::Right, QKeySequence(Qt::Key_3)},
        {"&Left", ModelView::Direction::Left, QKeySequence(QStringLiteral("Ctrl+3"))},
        {"&Top", ModelView::Direction::Top, QKeySequence(Qt::Key_7)},
        {"Botto&m", ModelView::Direction::Bottom, QKeySequence(QStringLiteral("Ctrl+7"))},
        {"&Iso", ModelView::Direction::Iso, QKeySequence(Qt::Key_0)},
    };
    for (const Preset& preset : presets) {
        const ModelView::Direction direction = preset.direction;
        QAction* action = view->addAction(tr(preset.name), this, [this, direction] { view_->setDirection(direction); });
        action->setShortcut(preset.key);
    }
    QMenu* upMenu = view->addMenu(tr("&Up axis"));
    auto* upGroup = new QActionGroup(this);
    QAction* zUp = upMenu->addAction(tr("&Z up (machine)"));
    yUpAction_ = upMenu->addAction(tr("&Y up (OBJ, glTF)"));
    for (QAction* a : {zUp, yUpAction_}) {
        a->setCheckable(true);
        upGroup->addAction(a);
    }
    zUp->setChecked(true);
    connect(yUpAction_, &QAction::toggled, this, [this](bool yUp) {
        view_->setUpAxis(yUp ? ModelView::UpAxis::Y : ModelView::UpAxis::Z);
    });
    view->addSeparator();
    edgesAction_ = view->addAction(tr("Show &edges"));
    edgesAction_->setCheckable(true);
    edgesAction_->setShortcut(Qt::Key_E);
    connect(edgesAction_, &QAction::toggled, view_, &ModelView::setEdgesVisible);
    problemsAction_ = view->addAction(tr("&Highlight problems"));
    problemsAction_->setCheckable(true);
    problemsAction_->setChecked(true);
    problemsAction_->setShortcut(Qt::Key_H);
    connect(problemsAction_, &QAction::toggled, view_, &ModelView::setProblemsVisible);
    view->addSeparator();
    view->addAction(dock_->toggleViewAction());
    view->addAction(planDock_->toggleViewAction());
    view->addAction(jobDock_->toggleViewAction());
    view->addAction(simulateDock_->toggleViewAction());
    view->addAction(machineDock_->toggleViewAction());
    view->addAction(composeDock_->toggleViewAction());

    QMenu* help = menuBar()->addMenu(tr("&Help"));
    help->addAction(tr("&About Fresa"), this, &MainWindow::showAbout);
    help->addAction(tr("About &Qt"), qApp, &QApplication::aboutQt);
}

void MainWindow::showOpenDialog()
{
    QSettings settings;
    const QString dir = settings.value(QStringLiteral("lastDirectory")).toString();
    // Upper-case variants too: file dialogs match patterns case-sensitively on Linux.
    const QString filter = tr("Meshes, projects and characters (*.stl *.obj *.ply *.off *.3mf *.fresa *.gltf *.glb *.fbx *.x "
                              "*.dae *.STL *.OBJ *.PLY *.OFF *.3MF *.FRESA *.GLTF *.GLB *.FBX *.X *.DAE);;"
                              "Meshes (*.stl *.obj *.ply *.off *.3mf *.STL *.OBJ *.PLY *.OFF *.3MF);;"
                              "Fresa projects (*.fresa);;"
                              "Rigged characters for Compose (*.gltf *.glb *.fbx *.x *.dae *.GLTF *.GLB *.FBX *.X *.DAE);;"
                              "All files (*)");
    const QString path = QFileDialog::getOpenFileName(this, tr("Open mesh, project or character"), dir, filter);
    if (path.isEmpty()) return;
    settings.setValue(QStringLiteral("lastDirectory"), QFileInfo(path).absolutePath());
    openFile(path);
}

void MainWindow::openFile(const QString& path)
{
    if (isProjectFile(path)) {
        openProject(path);
        return;
    }
    if (isCharacterFile(path)) {  // a rigged character goes to the Compose workspace
        setWorkspace(Workspace::Compose);
        composePanel_->loadCharacter(QFileInfo(path).absoluteFilePath());
        return;
    }
    restore_.reset();  // a mesh opened by hand ends any project restore in progress
    loadModel(QFileInfo(path).absoluteFilePath());
}

void MainWindow::loadModel(const QString& absolute)
{
    // A plan still running is for the model about to be replaced: stop it now (the plan
    // on screen stays until the new model arrives).
    if (planWorker_.busy()) {
        planWorker_.invalidate();
        planPanel_->setState(model_ != nullptr, false);
    }
    if (jobWorker_.busy() || pendingJob_) {
        jobWorker_.invalidate();
        pendingJob_ = false;
        updateJobPanel();
    }
    auto progress = loader_.load(absolute);
    progress_->track(std::move(progress), tr("Loading %1").arg(QFileInfo(absolute).fileName()));
    statusBar()->clearMessage();
}

void MainWindow::onLoaded(const std::shared_ptr<LoadedModel>& model)
{
    progress_->finish();
    model_ = model;
    asRead_ = model;
    ++modelId_;
    dropPlan();
    panel_->resetUnitsChoice();
    // A saliency file painted for the previous model has its face count: not this one's.
    if (!restore_) planPanel_->setQuietly("saliency-file", "");
    const QString name = QFileInfo(model->path).fileName();
    view_->setModel(model->mesh, model->report);
    view_->setEdgesVisible(edgesAction_->isChecked());
    view_->setProblemsVisible(problemsAction_->isChecked());
    view_->setStockPreview(planPanel_->stockPreview());
    panel_->setReport(name, model->report, model->seconds);
    statusFile_->setText(tr("%1 — %2 faces, %3 vertices")
                             .arg(name, QString::fromStdString(count(model->mesh.faceCount())),
                                  QString::fromStdString(count(model->mesh.vertexCount()))));
    statusFile_->setToolTip(model->path);
    if (!restore_) {
        // A new model starts a new project: its parameters' history belongs to the old one.
        projectFile_.clear();
        undo_->clear();
        resultsChanged_ = false;
        undo_->setClean();
    }
    updateModified();
    if (interactive_ && !restore_) addRecent(model->path);
    Q_EMIT modelShown(model->path);
    if (restore_ && !restore_->project.units.empty()) {
        // The units the user chose for a file without any (rescales the mesh as read).
        bool applied = false;
        for (const core::Unit u : {core::Unit::Millimetre, core::Unit::Centimetre, core::Unit::Metre, core::Unit::Inch})
            if (restore_->project.units == core::unitName(u)) applied = panel_->chooseUnit(u) || panel_->chosenUnit() == u;
        if (!applied)
            restore_->notes << tr("the saved units '%1' cannot be chosen for this model; it is shown as read")
                                   .arg(QString::fromStdString(restore_->project.units));
    }
    if (restore_) continueRestore();
}

void MainWindow::onFailed(const QString& path, const QString& message)
{
    progress_->finish();
    if (restore_) finishRestore(tr("the model %1 cannot be opened: %2").arg(path, message));
    statusBar()->showMessage(tr("Could not open %1").arg(QFileInfo(path).fileName()), 8000);
    if (interactive_) QMessageBox::critical(this, tr("Cannot open model"), message);
    Q_EMIT openFailed(path, message);
}

void MainWindow::onCancelled(const QString& path)
{
    progress_->finish();
    if (restore_) finishRestore(tr("loading the model was cancelled"));
    statusBar()->showMessage(tr("Loading %1 cancelled").arg(QFileInfo(path).fileName()), 5000);
}

void MainWindow::setWorkspace(Workspace workspace)
{
    QDockWidget* dock = workspace == Workspace::Plan        ? planDock_
                        : workspace == Workspace::Toolpaths ? jobDock_
                        : workspace == Workspace::Simulate  ? simulateDock_
                        : workspace == Workspace::Machine   ? machineDock_
                        : workspace == Workspace::Compose   ? composeDock_
                                                            : dock_;
    dock->show();
    dock->raise();
    workspaceShown(workspace);
    if (workspace == Workspace::Machine) {
        // The Machine panel is taller and wider than the others: DRO, jog pad, job, console.
        resizeDocks({machineDock_}, {440}, Qt::Horizontal);
        return;  // the view keeps its scene (the toolpaths being sent, when there are some)
    }
    view_->setScene(workspace == Workspace::Plan        ? ModelView::Scene::Plan
                    : workspace == Workspace::Toolpaths ? ModelView::Scene::Toolpaths
                    : workspace == Workspace::Simulate  ? ModelView::Scene::Simulate
                    : workspace == Workspace::Compose   ? ModelView::Scene::Compose
                                                        : ModelView::Scene::Model);
}

void MainWindow::showComposedModel(const core::Mesh& mesh, const QString& name)
{
    if (loader_.busy()) {  // the file being read would replace the composed model when it arrives
        statusBar()->showMessage(tr("A model is still loading: send the composed figurine again when it is shown"), 8000);
        return;
    }
    restore_.reset();
    auto model = std::make_shared<LoadedModel>();
    model->path = name.endsWith(QStringLiteral(".stl"), Qt::CaseInsensitive) ? name : name + QStringLiteral(".stl");
    model->mesh = mesh;
    model->report = core::checkMesh(model->mesh);
    onLoaded(model);
    setWorkspace(Workspace::Plan);
    statusBar()->showMessage(tr("%1 from the Compose workspace: plan it, or save it with the project").arg(model->path), 8000);
}

void MainWindow::dropPlan()
{
    planWorker_.invalidate();
    plan_.reset();
    setupWorker_.invalidate();
    fabrication_.reset();
    view_->clearPlan();
    planPanel_->clearOutcome();
    planPanel_->setState(model_ != nullptr, false);
    pendingJob_ = false;
    dropJob();
}

void MainWindow::startFabrication()
{
    if (!plan_ || !model_) return;
    fabrication_.reset();
    view_->clearSetupPreview();
    planPanel_->setFabricationRunning(true);
    auto progress = setupWorker_.run(plan_, planId_, cam::FabricationParams{}, model_->path);
    progress_->track(std::move(progress), tr("Computing the setups (stock and target per setup)"));
}

void MainWindow::showSetupPreview(int index)
{
    if (!fabrication_ || index < 0 || static_cast<std::size_t>(index) >= fabrication_->fabrication.setups.size()) {
        view_->clearSetupPreview();
        return;
    }
    const cam::FabricationSetup& st = fabrication_->fabrication.setups[static_cast<std::size_t>(index)];
    view_->setSetupPreview(st.stock, st.target, st.name.rfind("side", 0) == 0, fabrication_->stockLength);
}

void MainWindow::startPlan()
{
    if (!model_ || loader_.busy() || planWorker_.busy()) return;
    cam::PlanParams params;
    try {
        params = planPanel_->params();
    } catch (const core::Error& e) {
        const QString message = QString::fromStdString(e.what());
        if (interactive_) QMessageBox::warning(this, tr("Invalid parameter"), message);
        Q_EMIT planFailed(message);
        return;
    }
    startPlanWith(params);
}

void MainWindow::startPlanWith(const cam::PlanParams& params, const QString& label)
{
    if (!model_ || loader_.busy() || planWorker_.busy()) return;
    // Aliasing pointer: the worker keeps the loaded model alive, not a copy of its mesh.
    std::shared_ptr<const core::Mesh> mesh(model_, &model_->mesh);
    auto progress = planWorker_.run(std::move(mesh), modelId_, params);
    progress_->track(std::move(progress), label.isEmpty() ? tr("Planning %1").arg(QFileInfo(model_->path).fileName()) : label);
    planPanel_->setState(true, true);
    updateJobPanel();
    statusBar()->clearMessage();
}

void MainWindow::onPlanFinished(const std::shared_ptr<PlanOutcome>& outcome)
{
    progress_->finish();
    planPanel_->setState(model_ != nullptr, false);
    if (outcome->modelId != modelId_) {  // planned an older model (the worker drops these too)
        updateJobPanel();
        return;
    }
    plan_ = outcome;
    setupWorker_.invalidate();
    fabrication_.reset();
    view_->clearSetupPreview();
    dropJob();  // made from the previous plan
    const cam::Stock stock = outcome->params.prepare.stock();
    view_->setPlan(outcome->segmentation, outcome->plan.fit.centre, outcome->plan.axis.axis, stock.diameter,
                   stock.length);
    view_->setSaliencyColouring(planPanel_->saliencyView());
    view_->setBrushRadius(planPanel_->brushRadius());
    view_->setBrushActive(planPanel_->brushActive());
    planPanel_->showOutcome(*outcome);
    statusBar()->showMessage(tr("Planned: %n chart(s)", nullptr, static_cast<int>(outcome->plan.segmentation.charts.size())),
                             8000);
    resultsChanged_ = true;
    updateModified();
    Q_EMIT planShown();
    if (restore_) {
        if (!restore_->project.planFingerprint.empty() && planFingerprint(*outcome) != restore_->project.planFingerprint) {
            restore_->same = false;
            restore_->notes << tr("the recomputed plan differs from the saved one (another Fresa version or model?)");
        }
        if (!restore_->project.hasJob) {
            finishRestore();
            return;
        }
        JobRequest request;
        std::optional<gcode::Dialect> post;
        try {
            if (!restore_->project.resultPost.empty()) post = gcode::parseDialect(restore_->project.resultPost);
        } catch (const core::Error& e) {
            finishRestore(QString::fromStdString(e.what()));
            return;
        }
        if (!makeJobRequest(request, restore_->project.resultMachine, post, &restore_->project.resultJobParameters)) return;
        auto progress = jobWorker_.run(plan_, model_->path.toStdString(), planId_, request);
        progress_->track(std::move(progress), tr("Restoring the toolpaths of %1").arg(QFileInfo(restore_->file).fileName()));
        updateJobPanel();
        return;
    }
    if (pendingJob_) {
        pendingJob_ = false;
        runJobOnPlan();
    }
}

void MainWindow::onPlanFailed(const QString& message)
{
    progress_->finish();
    planPanel_->setState(model_ != nullptr, false);
    pendingJob_ = false;
    updateJobPanel();
    statusBar()->showMessage(tr("Planning failed"), 8000);
    if (interactive_) QMessageBox::critical(this, tr("Cannot plan this model"), message);
    Q_EMIT planFailed(message);
    if (restore_) finishRestore(tr("planning failed: %1").arg(message));
}

void MainWindow::onPlanCancelled()
{
    progress_->finish();
    planPanel_->setState(model_ != nullptr, false);
    pendingJob_ = false;
    updateJobPanel();
    statusBar()->showMessage(plan_ ? tr("Planning cancelled; the previous plan is still shown") : tr("Planning cancelled"),
                             5000);
    Q_EMIT planCancelled();
    if (restore_) finishRestore(tr("restoring the plan was cancelled"));
}

void MainWindow::updateJobPanel()
{
    const bool running = jobWorker_.busy();
    jobPanel_->setState(model_ != nullptr, planWorker_.busy(), running, job_ != nullptr);
    exportAction_->setEnabled(job_ != nullptr && !running && !planWorker_.busy());
}

void MainWindow::dropJob()
{
    ++planId_;
    jobWorker_.invalidate();
    job_.reset();
    view_->clearJob();
    simulatePanel_->clearJob();
    jobPanel_->clearOutcome();
    updateJobPanel();
}

void MainWindow::startJob()
{
    if (!model_ || loader_.busy() || planWorker_.busy() || jobWorker_.busy() || pendingJob_) return;
    if (!plan_) {
        // The toolpaths need a plan: make it first with the Plan panel's parameters.
        pendingJob_ = true;
        startPlan();
        if (!planWorker_.busy()) pendingJob_ = false;  // the plan did not start (bad parameter)
        updateJobPanel();
        return;
    }
    runJobOnPlan();
}

bool MainWindow::makeJobRequest(JobRequest& request, const std::string& machineName,
                                const std::optional<gcode::Dialect>& post, const std::map<std::string, std::string>* jobValues)
{
    try {
        if (!resourcesError_.empty()) throw core::InputError(resourcesError_);
        if (machineName.empty())
            throw core::InputError(jobPanel_->resources() / "machines", "no machine profile (*.json) found");
        if (jobValues != nullptr) {
            request.params = cam::JobParams{};
            for (const auto& [name, value] : *jobValues)
                if (!cam::setJobParameter(request.params, name, value))
                    throw core::UsageError("the project's job parameter '" + name + "' is unknown to this Fresa");
        } else {
            request.params = jobPanel_->params();
        }
        request.machine = machine::loadProfileByName(machineName, jobPanel_->resources());
        request.tools = machine::loadToolLibrary(jobPanel_->toolLibraryPath());
        request.dialect = post ? *post : gcode::parseDialect(request.machine.post);
    } catch (const core::Error& e) {
        const QString message = QString::fromStdString(e.what());
        if (interactive_) QMessageBox::warning(this, tr("Cannot make the toolpaths"), message);
        Q_EMIT jobFailed(message);
        if (restore_) finishRestore(tr("cannot make the toolpaths: %1").arg(message));
        return false;
    }
    return true;
}

void MainWindow::runJobOnPlan()
{
    if (!model_ || !plan_ || jobWorker_.busy()) return;
    JobRequest request;
    if (!makeJobRequest(request, jobPanel_->machineName(), jobPanel_->post(), nullptr)) return;
    auto progress = jobWorker_.run(plan_, model_->path.toStdString(), planId_, request);
    progress_->track(std::move(progress), tr("Making toolpaths for %1").arg(QFileInfo(model_->path).fileName()));
    updateJobPanel();
    statusBar()->clearMessage();
}

void MainWindow::onJobFinished(const std::shared_ptr<JobOutcome>& outcome)
{
    progress_->finish();
    if (outcome->planId != planId_) {  // made from an older plan (the worker drops these too)
        updateJobPanel();
        return;
    }
    job_ = outcome;
    // Aliasing pointer: the view keeps the outcome alive, not a copy of the job.
    view_->setJob(std::shared_ptr<const cam::Job>(outcome, &outcome->job), outcome->plan);
    jobPanel_->showOutcome(*outcome);  // selects setup 1, which the view then shows
    simulatePanel_->setJob(job_);      // prepares the simulation in the background
    updateJobPanel();
    statusBar()->showMessage(tr("Toolpaths: %n setup(s)", nullptr, static_cast<int>(outcome->job.setups.size())), 8000);
    resultsChanged_ = true;
    updateModified();
    Q_EMIT jobShown();
    if (restore_) {
        const bool jobSame = restore_->project.jobFingerprint.empty() || jobFingerprint(*outcome) == restore_->project.jobFingerprint;
        if (!jobSame) {
            restore_->same = false;
            restore_->notes << tr("the recomputed toolpaths differ from the saved ones (another Fresa version, machine "
                                  "profile or tool library?)");
        }
        if (restore_->project.hasVerify) restoreVerification(jobSame);
        finishRestore();
    }
}

void MainWindow::onJobFailed(const QString& message)
{
    progress_->finish();
    updateJobPanel();
    statusBar()->showMessage(tr("Making the toolpaths failed"), 8000);
    if (interactive_) QMessageBox::critical(this, tr("Cannot make the toolpaths"), message);
    Q_EMIT jobFailed(message);
    if (restore_) finishRestore(tr("making the toolpaths failed: %1").arg(message));
}

void MainWindow::onJobCancelled()
{
    progress_->finish();
    updateJobPanel();
    statusBar()->showMessage(job_ ? tr("Toolpaths cancelled; the previous toolpaths are still shown")
                                  : tr("Toolpaths cancelled"),
                             5000);
    Q_EMIT jobCancelled();
    if (restore_) finishRestore(tr("restoring the toolpaths was cancelled"));
}

QString MainWindow::exportJob(const QString& dir)
{
    QString error;
    if (!job_) error = tr("There are no toolpaths to export yet: press Make toolpaths first.");
    else {
        try {
            exportJobFolder(*job_, dir.toStdString());
        } catch (const core::Error& e) {
            error = QString::fromStdString(e.what());
        } catch (const std::exception& e) {
            error = tr("exporting failed: %1").arg(QString::fromStdString(e.what()));
        }
    }
    if (!error.isEmpty()) {
        statusBar()->showMessage(tr("Export failed"), 8000);
        if (interactive_) QMessageBox::critical(this, tr("Cannot export the job"), error);
    } else {
        statusBar()->showMessage(tr("Job exported to %1").arg(dir), 8000);
        machinePanel_->setJobFolder(dir);  // its programs are what the Machine workspace sends
    }
    return error;
}

void MainWindow::showExportDialog()
{
    if (!job_) return;
    QSettings settings;
    const QString start = settings.value(QStringLiteral("lastExportDirectory"), QFileInfo(model_ ? model_->path : QString()).absolutePath()).toString();
    const QString dir = QFileDialog::getExistingDirectory(this, tr("Export job folder"), start);
    if (dir.isEmpty()) return;
    settings.setValue(QStringLiteral("lastExportDirectory"), dir);
    exportJob(dir);
}

QImage MainWindow::grabWindow()
{
    QImage image = grab().toImage().convertToFormat(QImage::Format_RGB32);
    // QWidget::grab() does not reliably capture a native OpenGL child: paint the view's
    // framebuffer over its place.
    const QImage gl = view_->grabView();
    QPainter painter(&image);
    painter.drawImage(QRect(view_->mapTo(this, QPoint(0, 0)), view_->size()), gl);
    painter.end();
    return image;
}

QStringList MainWindow::recentFiles() const
{
    return QSettings().value(QLatin1String(recentKey)).toStringList();
}

void MainWindow::setRecentFiles(const QStringList& files)
{
    QSettings().setValue(QLatin1String(recentKey), QStringList(files.mid(0, maxRecentFiles)));
}

void MainWindow::addRecent(const QString& path)
{
    QStringList files = recentFiles();
    files.removeAll(path);
    files.prepend(path);
    setRecentFiles(files);
}

void MainWindow::rebuildRecentMenu()
{
    recentMenu_->clear();
    const QStringList files = recentFiles();
    for (int i = 0; i < files.size(); ++i) {
        const QString path = files[i];
        // &1..&9, then 1&0: keyboard access like every desktop app's recent list.
        const QString number = i < 9 ? QStringLiteral("&%1").arg(i + 1) : QStringLiteral("1&0");
        QAction* action = recentMenu_->addAction(QStringLiteral("%1  %2").arg(number, QFileInfo(path).fileName()),
                                                 this, [this, path] { openRecent(path); });
        action->setToolTip(path);
        action->setStatusTip(path);
    }
    if (files.isEmpty()) recentMenu_->addAction(tr("(none)"))->setEnabled(false);
    recentMenu_->addSeparator();
    QAction* clear = recentMenu_->addAction(tr("&Clear list"), this, [this] { setRecentFiles({}); });
    clear->setEnabled(!files.isEmpty());
}

void MainWindow::openRecent(const QString& path)
{
    if (!QFileInfo::exists(path)) {
        QStringList files = recentFiles();
        files.removeAll(path);
        setRecentFiles(files);
        QMessageBox::warning(this, tr("File not found"),
                             tr("%1 no longer exists; it was removed from the recent files.").arg(path));
        return;
    }
    openFile(path);
}

void MainWindow::dragEnterEvent(QDragEnterEvent* event)
{
    if (!firstDroppedMesh(event->mimeData()).isEmpty()) event->acceptProposedAction();
}

void MainWindow::dropEvent(QDropEvent* event)
{
    const QString path = firstDroppedMesh(event->mimeData());
    if (path.isEmpty()) return;
    event->acceptProposedAction();
    openFile(path);
}

void MainWindow::closeEvent(QCloseEvent* event)
{
    if (interactive_ && projectModified()) {
        const auto answer = QMessageBox::question(
            this, tr("Unsaved changes"),
            tr("The project has unsaved parameter changes or results. Save them before closing?"),
            QMessageBox::Save | QMessageBox::Discard | QMessageBox::Cancel, QMessageBox::Save);
        if (answer == QMessageBox::Cancel) {
            event->ignore();
            return;
        }
        if (answer == QMessageBox::Save) {
            saveOrAsk();
            if (projectModified()) {  // the save was cancelled or failed
                event->ignore();
                return;
            }
        }
    }
    if (interactive_ && machinePanel_->jobActive() &&
        QMessageBox::question(this, tr("A job is streaming"),
                              tr("Closing Fresa stops sending the job; the controller runs what it has buffered. "
                                 "Stop the job first to hold and reset the machine. Close anyway?")) != QMessageBox::Yes) {
        event->ignore();
        return;
    }
    if (interactive_) {
        QSettings settings;
        settings.setValue(QStringLiteral("mainWindow/geometry"), saveGeometry());
        settings.setValue(QStringLiteral("mainWindow/state"), saveState());
        settings.setValue(QStringLiteral("view/showEdges"), edgesAction_->isChecked());
        settings.setValue(QStringLiteral("view/showProblems"), problemsAction_->isChecked());
        settings.setValue(QStringLiteral("view/yUp"), yUpAction_->isChecked());
    }
    QMainWindow::closeEvent(event);
}

void MainWindow::showAbout()
{
    QMessageBox::about(this, tr("About Fresa"),
                       tr("<h3>Fresa %3</h3>"
                          "<p>A CAM workstation for 4-axis CNC routers: compose a figurine, plan how a "
                          "4-axis machine carves it from one cylinder of stock, verify and stream the G-code.</p>"
                          "<p>Licence: GPL-3.0-or-later.</p>"
                          "<p>Built with Qt %1 and VTK %2.</p>")
                           .arg(QString::fromLatin1(qVersion()), ModelView::vtkVersionText(), QString::fromLatin1(cli::version())));
}

} // namespace fresa::app

namespace fresa::app {

void MainWindow::applyUnits(double fileToMillimetres)
{
    if (!asRead_ || loader_.busy()) return;
    // From the numbers as read, never from an earlier choice: choosing twice does not compound.
    auto scaled = std::make_shared<LoadedModel>(*asRead_);
    for (auto& v : scaled->mesh.vertices) v *= fileToMillimetres;
    scaled->mesh.units = core::Unit::Millimetre;
    scaled->report = core::checkMesh(scaled->mesh);
    if (planWorker_.busy()) planWorker_.invalidate();
    if (jobWorker_.busy() || pendingJob_) {
        jobWorker_.invalidate();
        pendingJob_ = false;
    }
    model_ = scaled;
    ++modelId_;
    dropPlan();
    const QString name = QFileInfo(scaled->path).fileName();
    view_->setModel(scaled->mesh, scaled->report);
    view_->setStockPreview(planPanel_->stockPreview());
    panel_->setReport(name, scaled->report, scaled->seconds);
    statusBar()->showMessage(tr("%1 read as %2 mm per file unit").arg(name).arg(fileToMillimetres), 8000);
    if (!restore_) {  // the choice is saved with the project
        resultsChanged_ = true;
        updateModified();
    }
}

void MainWindow::workspaceShown(Workspace workspace)
{
    workspace_ = workspace;
    QAction* action = modeActions_[static_cast<std::size_t>(workspace)];
    if (action != nullptr && !action->isChecked()) action->setChecked(true);
}

void MainWindow::pushEdit(int panelId, const std::vector<ParamChange>& changes)
{
    if (changes.empty()) return;
    ParamEditCommand::Apply apply;
    QString panel;
    if (panelId == planPanelId) {
        panel = tr("Plan");
        apply = [this](const std::string& name, const std::string& text) { planPanel_->setQuietly(name, text); };
    } else {
        panel = tr("Toolpaths");
        apply = [this](const std::string& name, const std::string& text) { jobPanel_->setQuietly(name, text); };
    }
    undo_->push(new ParamEditCommand(panel, panelId, std::move(apply), changes));
    updateModified();
}

bool MainWindow::projectModified() const { return model_ != nullptr && (!undo_->isClean() || resultsChanged_); }

void MainWindow::updateModified()
{
    QString name;
    if (!projectFile_.isEmpty()) name = QFileInfo(projectFile_).fileName();
    else if (model_) name = QFileInfo(model_->path).fileName();
    setWindowTitle(name.isEmpty() ? QStringLiteral("Fresa[*]") : tr("%1[*] — Fresa").arg(name));
    setWindowModified(projectModified());
}

void MainWindow::openProject(const QString& path)
{
    const QString absolute = QFileInfo(path).absoluteFilePath();
    Project project;
    try {
        project = readProject(absolute.toStdString());
    } catch (const core::Error& e) {
        const QString message = QString::fromStdString(e.what());
        statusBar()->showMessage(tr("Could not open %1").arg(QFileInfo(path).fileName()), 8000);
        if (interactive_) QMessageBox::critical(this, tr("Cannot open project"), message);
        Q_EMIT openFailed(absolute, message);
        return;
    }
    // The panels first: every value is checked before anything changes on screen.
    QStringList problems;
    const auto apply = [&](auto* panel, const std::map<std::string, std::string>& values, const char* what) {
        for (const auto& [name, value] : values) {
            try {
                if (!panel->setQuietly(name, value))
                    problems << tr("%1 parameter '%2' is unknown to this Fresa; ignored").arg(QLatin1String(what), QString::fromStdString(name));
            } catch (const core::Error& e) {
                problems << tr("%1 parameter '%2': %3; the default is kept")
                                .arg(QLatin1String(what), QString::fromStdString(name), QString::fromStdString(e.what()));
            }
        }
    };
    planPanel_->resetToDefaults();
    jobPanel_->resetToDefaults();
    apply(planPanel_, project.planParameters, "plan");
    apply(jobPanel_, project.jobParameters, "toolpaths");
    if (!project.machine.empty() && !jobPanel_->setQuietly("machine", project.machine))
        problems << tr("machine profile '%1' is not installed; %2 is used")
                        .arg(QString::fromStdString(project.machine), QString::fromStdString(jobPanel_->machineName()));
    try {
        jobPanel_->setQuietly("post", project.post);
    } catch (const core::Error& e) {
        problems << tr("post: %1").arg(QString::fromStdString(e.what()));
    }
    undo_->clear();
    restore_ = Restore{project, absolute, problems, problems.isEmpty()};
    projectFile_ = absolute;
    if (const auto w = workspaceFromName(project.workspace)) setWorkspace(*w);
    if (interactive_) addRecent(absolute);
    loadModel(QString::fromStdString(project.model.string()));
}

void MainWindow::continueRestore()
{
    Restore& r = *restore_;
    if (!r.project.modelSha256.empty()) {
        std::string sha;
        try {
            sha = core::sha256File(r.project.model);
        } catch (const core::Error&) {
        }
        if (sha != r.project.modelSha256) {
            r.same = false;
            r.notes << tr("the model file has changed since the project was saved");
        }
    }
    if (!r.project.hasPlan) {
        finishRestore();
        return;
    }
    cam::PlanParams params;
    for (const auto& [name, value] : r.project.resultPlanParameters) {
        try {
            if (!cam::setPlanParameter(params, name, value)) {
                finishRestore(tr("the saved plan's parameter '%1' is unknown to this Fresa").arg(QString::fromStdString(name)));
                return;
            }
        } catch (const core::Error& e) {
            finishRestore(tr("the saved plan's parameter '%1': %2").arg(QString::fromStdString(name), QString::fromStdString(e.what())));
            return;
        }
    }
    startPlanWith(params, tr("Restoring the plan of %1").arg(QFileInfo(r.file).fileName()));
}

void MainWindow::restoreVerification(bool jobSame)
{
    Restore& r = *restore_;
    if (!jobSame) {
        // Toolpaths that differ from the saved ones were not what the saved verification cut.
        r.notes << tr("the saved verification is of the toolpaths as they were saved; it was not loaded (verify again "
                      "in the Simulate workspace)");
        return;
    }
    const std::filesystem::path dir = projectResultsDir(r.file.toStdString()) / "verify";
    try {
        cam::VerifyReport report = cam::readVerifyReport(dir);
        if (!r.project.verifyFingerprint.empty() && core::sha256File(dir / "verify.json") != r.project.verifyFingerprint) {
            r.same = false;
            r.notes << tr("the saved verification (verify/verify.json) was changed after saving; it is shown as it is now");
        }
        simulatePanel_->restoreVerification(std::move(report));
    } catch (const core::Error& e) {
        r.same = false;
        r.notes << tr("the saved verification could not be read: %1").arg(QString::fromStdString(e.what()));
    }
}

void MainWindow::finishRestore(const QString& failure)
{
    if (!restore_) return;
    Restore r = std::move(*restore_);
    restore_.reset();
    if (!failure.isEmpty()) {
        r.same = false;
        r.notes << failure;
    }
    // The saved job folder is what the Machine workspace sends, as after an export.
    const std::filesystem::path jobDir = projectResultsDir(r.file.toStdString()) / "job";
    if (r.project.hasJob && std::filesystem::exists(jobDir / "job.json"))
        machinePanel_->setJobFolder(QString::fromStdString(jobDir.string()));
    resultsChanged_ = false;
    undo_->setClean();
    updateModified();
    const QString notes = r.notes.join(QStringLiteral("\n"));
    if (r.same) {
        statusBar()->showMessage(tr("Opened %1").arg(QFileInfo(r.file).fileName()), 8000);
    } else {
        statusBar()->showMessage(tr("Opened %1, with differences (see the message)").arg(QFileInfo(r.file).fileName()), 8000);
        if (interactive_) QMessageBox::warning(this, tr("Project opened with differences"), notes);
    }
    Q_EMIT projectRestored(r.same, notes);
}

void MainWindow::writeProjectResults(Project& project, const std::filesystem::path& file)
{
    namespace fs = std::filesystem;
    const fs::path results = projectResultsDir(file);
    project.hasPlan = plan_ != nullptr;
    project.hasJob = job_ != nullptr;
    project.hasVerify = false;
    project.verifyFingerprint.clear();
    if (!plan_) return;
    // Staged beside the target, then swapped in with renames: an interrupted save leaves
    // the previous results (and the previous project file) as they were.
    StagedFolder staged(results, "saving");
    const fs::path& staging = staged.path();
    project.resultPlanParameters = cam::planParameterValues(plan_->params);
    project.planFingerprint = planFingerprint(*plan_);
    if (job_) {
        exportJobFolder(*job_, staging / "job");  // the job folder, with its plan/ inside
        project.resultMachine = job_->request.machine.name;
        project.resultPost = std::string(gcode::dialectName(job_->request.dialect));
        project.resultJobParameters = cam::jobParameterValues(job_->request.params);
        project.jobFingerprint = jobFingerprint(*job_);
        // The verification of this job, as `fresa verify JOB -o` writes it.
        if (const auto verification = simulatePanel_->verification(); verification && verification->input) {
            const fs::path verifyDir = staging / "verify";
            cam::writeVerifyReport(verification->input->input, verification->params, verification->result, verifyDir);
            project.hasVerify = true;
            project.verifyFingerprint = core::sha256File(verifyDir / "verify.json");
        }
    } else {
        const std::string path = model_->path.toStdString();
        std::string sha;
        try {
            sha = core::sha256File(path);
        } catch (const core::Error&) {
        }
        cam::writePlan(plan_->plan, plan_->params, cam::PlanSource{path, sha}, staging / "plan");
    }
    staged.commit(StagedFolder::Existing::Replace);
}

QString MainWindow::saveProject(const QString& path)
{
    QString error;
    if (!model_) error = tr("There is nothing to save yet: open a model first.");
    else if (planWorker_.busy() || jobWorker_.busy() || restore_)
        error = tr("Wait for the plan or the toolpaths to finish (or cancel them) before saving.");
    if (error.isEmpty()) {
        QString file = QFileInfo(path).absoluteFilePath();
        if (!isProjectFile(file)) file += QStringLiteral(".fresa");
        try {
            const std::filesystem::path folder = std::filesystem::path(file.toStdString()).parent_path();
            if (!std::filesystem::is_directory(folder))
                throw core::OutputError(folder, "the folder does not exist; the project was not saved");
            Project project;
            project.model = model_->path.toStdString();
            try {
                project.modelSha256 = core::sha256File(project.model);
            } catch (const core::Error&) {
            }
            if (panel_->chosenUnit() != core::Unit::Unknown) project.units = core::unitName(panel_->chosenUnit());
            project.planParameters = planPanel_->values();
            project.jobParameters = jobPanel_->values();
            project.machine = jobPanel_->machineName();
            const auto post = jobPanel_->post();
            project.post = post ? std::string(gcode::dialectName(*post)) : std::string();
            project.workspace = workspaceName(workspace_);
            writeProjectResults(project, file.toStdString());
            if (!project.hasPlan) {  // no results any more: the old folder would be stale
                std::error_code ignored;
                std::filesystem::remove_all(projectResultsDir(file.toStdString()), ignored);
            }
            writeProject(project, file.toStdString());
            projectFile_ = file;
            resultsChanged_ = false;
            undo_->setClean();
            updateModified();
            if (interactive_) addRecent(file);
            statusBar()->showMessage(tr("Saved %1").arg(QFileInfo(file).fileName()), 8000);
            Q_EMIT projectSaved(file);
        } catch (const core::Error& e) {
            error = QString::fromStdString(e.what());
        } catch (const std::exception& e) {
            error = tr("saving failed: %1").arg(QString::fromStdString(e.what()));
        }
    }
    if (!error.isEmpty()) {
        statusBar()->showMessage(tr("Save failed"), 8000);
        if (interactive_) QMessageBox::critical(this, tr("Cannot save the project"), error);
    }
    return error;
}

void MainWindow::saveOrAsk()
{
    if (projectFile_.isEmpty()) showSaveDialog();
    else saveProject(projectFile_);
}

void MainWindow::showSaveDialog()
{
    if (!model_) return;
    const QString start = !projectFile_.isEmpty()
                              ? projectFile_
                              : QFileInfo(model_->path).absolutePath() + QLatin1Char('/') +
                                    QFileInfo(model_->path).completeBaseName() + QStringLiteral(".fresa");
    const QString path = QFileDialog::getSaveFileName(this, tr("Save project"), start, tr("Fresa projects (*.fresa)"));
    if (path.isEmpty()) return;
    saveProject(path);
}

} // namespace fresa::app
