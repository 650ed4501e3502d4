// SPDX-License-Identifier: GPL-3.0-or-later
#include "gui/main_window.hpp"

#include "cli/cli.hpp"

#include "gui/check_panel.hpp"
#include "gui/job_panel.hpp"
#include "gui/machine_panel.hpp"
#include "gui/model_view.hpp"
#include "gui/plan_panel.hpp"
#include "gui/progress_widget.hpp"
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
#include <QUrl>

#include "fresa/core/error.hpp"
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
        if (MainWindow::meshSuffixes().contains(QFileInfo(path).suffix().toLower())) return path;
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

} // namespace

const QStringList& MainWindow::meshSuffixes()
{
    static const QStringList suffixes{QStringLiteral("stl"), QStringLiteral("obj"), QStringLiteral("ply"),
                                      QStringLiteral("off"), QStringLiteral("3mf")};
    return suffixes;
}

MainWindow::MainWindow(bool interactive, QWidget* parent)
    : QMainWindow(parent), interactive_(interactive), view_(new ModelView(this)), panel_(new CheckPanel(this)),
      dock_(new QDockWidget(tr("Mesh check"), this)), planPanel_(new PlanPanel(this)),
      planDock_(new QDockWidget(tr("Plan"), this)), jobPanel_(new JobPanel(findResources(resourcesError_), this)),
      jobDock_(new QDockWidget(tr("Toolpaths"), this)), machinePanel_(new MachinePanel(interactive, this)),
      machineDock_(new QDockWidget(tr("Machine"), this)), progress_(new ProgressWidget(this)), statusFile_(new QLabel(this))
{
    setWindowTitle(QStringLiteral("Fresa"));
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
    machineDock_->setObjectName(QStringLiteral("machineDock"));
    machineDock_->setWidget(machinePanel_);
    machineDock_->setAllowedAreas(Qt::LeftDockWidgetArea | Qt::RightDockWidgetArea);
    addDockWidget(Qt::RightDockWidgetArea, machineDock_);
    machineDock_->setMinimumWidth(360);
    tabifyDockWidget(jobDock_, machineDock_);
    dock_->raise();
    // The raised dock is the workspace: its scene is the one the 3D view draws.
    connect(dock_, &QDockWidget::visibilityChanged, this, [this](bool visible) {
        if (visible) view_->setScene(ModelView::Scene::Model);
    });
    connect(planDock_, &QDockWidget::visibilityChanged, this, [this](bool visible) {
        if (visible) view_->setScene(ModelView::Scene::Plan);
    });
    connect(jobDock_, &QDockWidget::visibilityChanged, this, [this](bool visible) {
        if (visible) view_->setScene(ModelView::Scene::Toolpaths);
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

MainWindow::~MainWindow() = default;

void MainWindow::createActions()
{
    QMenu* file = menuBar()->addMenu(tr("&File"));
    QAction* open = file->addAction(tr("&Open…"), this, &MainWindow::showOpenDialog);
    open->setShortcut(QKeySequence::Open);
    recentMenu_ = file->addMenu(tr("Open &Recent"));
    connect(recentMenu_, &QMenu::aboutToShow, this, &MainWindow::rebuildRecentMenu);
    rebuildRecentMenu();
    file->addSeparator();
    exportAction_ = file->addAction(tr("&Export Job Folder…"), this, &MainWindow::showExportDialog);
    exportAction_->setShortcut(QKeySequence(QStringLiteral("Ctrl+Shift+E")));
    exportAction_->setEnabled(false);
    file->addSeparator();
    QAction* quit = file->addAction(tr("&Quit"), this, &QWidget::close);
    quit->setShortcut(QKeySequence::Quit);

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
    view->addAction(machineDock_->toggleViewAction());

    QMenu* help = menuBar()->addMenu(tr("&Help"));
    help->addAction(tr("&About Fresa"), this, &MainWindow::showAbout);
    help->addAction(tr("About &Qt"), qApp, &QApplication::aboutQt);
}

void MainWindow::showOpenDialog()
{
    QSettings settings;
    const QString dir = settings.value(QStringLiteral("lastDirectory")).toString();
    // Upper-case variants too: file dialogs match patterns case-sensitively on Linux.
    const QString filter = tr("Meshes (*.stl *.obj *.ply *.off *.3mf *.STL *.OBJ *.PLY *.OFF *.3MF);;All files (*)");
    const QString path = QFileDialog::getOpenFileName(this, tr("Open mesh"), dir, filter);
    if (path.isEmpty()) return;
    settings.setValue(QStringLiteral("lastDirectory"), QFileInfo(path).absolutePath());
    openFile(path);
}

void MainWindow::openFile(const QString& path)
{
    const QString absolute = QFileInfo(path).absoluteFilePath();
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
    ++modelId_;
    dropPlan();
    const QString name = QFileInfo(model->path).fileName();
    view_->setModel(model->mesh, model->report);
    view_->setEdgesVisible(edgesAction_->isChecked());
    view_->setProblemsVisible(problemsAction_->isChecked());
    panel_->setReport(name, model->report, model->seconds);
    statusFile_->setText(tr("%1 — %2 faces, %3 vertices")
                             .arg(name, QString::fromStdString(count(model->mesh.faceCount())),
                                  QString::fromStdString(count(model->mesh.vertexCount()))));
    statusFile_->setToolTip(model->path);
    setWindowTitle(tr("%1 — Fresa").arg(name));
    if (interactive_) addRecent(model->path);
    Q_EMIT modelShown(model->path);
}

void MainWindow::onFailed(const QString& path, const QString& message)
{
    progress_->finish();
    statusBar()->showMessage(tr("Could not open %1").arg(QFileInfo(path).fileName()), 8000);
    if (interactive_) QMessageBox::critical(this, tr("Cannot open model"), message);
    Q_EMIT openFailed(path, message);
}

void MainWindow::onCancelled(const QString& path)
{
    progress_->finish();
    statusBar()->showMessage(tr("Loading %1 cancelled").arg(QFileInfo(path).fileName()), 5000);
}

void MainWindow::setWorkspace(Workspace workspace)
{
    QDockWidget* dock = workspace == Workspace::Plan        ? planDock_
                        : workspace == Workspace::Toolpaths ? jobDock_
                        : workspace == Workspace::Machine   ? machineDock_
                                                            : dock_;
    dock->show();
    dock->raise();
    if (workspace == Workspace::Machine) {
        // The Machine panel is taller and wider than the others: DRO, jog pad, job, console.
        resizeDocks({machineDock_}, {440}, Qt::Horizontal);
        return;  // the view keeps its scene (the toolpaths being sent, when there are some)
    }
    view_->setScene(workspace == Workspace::Plan        ? ModelView::Scene::Plan
                    : workspace == Workspace::Toolpaths ? ModelView::Scene::Toolpaths
                                                        : ModelView::Scene::Model);
}

void MainWindow::dropPlan()
{
    planWorker_.invalidate();
    plan_.reset();
    view_->clearPlan();
    planPanel_->clearOutcome();
    planPanel_->setState(model_ != nullptr, false);
    pendingJob_ = false;
    dropJob();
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
    // Aliasing pointer: the worker keeps the loaded model alive, not a copy of its mesh.
    std::shared_ptr<const core::Mesh> mesh(model_, &model_->mesh);
    auto progress = planWorker_.run(std::move(mesh), modelId_, params);
    progress_->track(std::move(progress), tr("Planning %1").arg(QFileInfo(model_->path).fileName()));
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
    dropJob();  // made from the previous plan
    const cam::Stock stock = outcome->params.prepare.stock();
    view_->setPlan(outcome->segmentation, outcome->plan.fit.centre, outcome->plan.axis.axis, stock.diameter,
                   stock.length);
    view_->setSaliencyColouring(planPanel_->saliencyView());
    planPanel_->showOutcome(*outcome);
    statusBar()->showMessage(tr("Planned: %n chart(s)", nullptr, static_cast<int>(outcome->plan.segmentation.charts.size())),
                             8000);
    Q_EMIT planShown();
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

void MainWindow::runJobOnPlan()
{
    if (!model_ || !plan_ || jobWorker_.busy()) return;
    JobRequest request;
    try {
        if (!resourcesError_.empty()) throw core::InputError(resourcesError_);
        const std::string machineName = jobPanel_->machineName();
        if (machineName.empty())
            throw core::InputError(jobPanel_->resources() / "machines", "no machine profile (*.json) found");
        request.params = jobPanel_->params();
        request.machine = machine::loadProfileByName(machineName, jobPanel_->resources());
        request.tools = machine::loadToolLibrary(jobPanel_->resources() / "tools" / "tools.json");
        const auto post = jobPanel_->post();
        request.dialect = post ? *post : gcode::parseDialect(request.machine.post);
    } catch (const core::Error& e) {
        const QString message = QString::fromStdString(e.what());
        if (interactive_) QMessageBox::warning(this, tr("Cannot make the toolpaths"), message);
        Q_EMIT jobFailed(message);
        return;
    }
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
    updateJobPanel();
    statusBar()->showMessage(tr("Toolpaths: %n setup(s)", nullptr, static_cast<int>(outcome->job.setups.size())), 8000);
    Q_EMIT jobShown();
}

void MainWindow::onJobFailed(const QString& message)
{
    progress_->finish();
    updateJobPanel();
    statusBar()->showMessage(tr("Making the toolpaths failed"), 8000);
    if (interactive_) QMessageBox::critical(this, tr("Cannot make the toolpaths"), message);
    Q_EMIT jobFailed(message);
}

void MainWindow::onJobCancelled()
{
    progress_->finish();
    updateJobPanel();
    statusBar()->showMessage(job_ ? tr("Toolpaths cancelled; the previous toolpaths are still shown")
                                  : tr("Toolpaths cancelled"),
                             5000);
    Q_EMIT jobCancelled();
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
