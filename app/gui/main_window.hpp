// Fresa — the main window: menus, the 3D view, the "Mesh check", "Plan", "Toolpaths" and
// "Machine" docks (tabbed, one per workspace), recent files, drag and drop, and the status
// bar. Loading runs in MeshLoader's worker thread, planning in PlanWorker's, the toolpaths
// in JobWorker's, the controller link in MachineWorker's.
// SPDX-License-Identifier: GPL-3.0-or-later
#pragma once

#include "gui/mesh_loader.hpp"
#include "gui/job_worker.hpp"
#include "gui/plan_worker.hpp"

#include <QMainWindow>
#include <QStringList>

#include <memory>

class QAction;
class QDockWidget;
class QLabel;
class QMenu;

namespace fresa::app {

class CheckPanel;
class JobPanel;
class MachinePanel;
class ModelView;
class PlanPanel;
class ProgressWidget;

class MainWindow final : public QMainWindow {
    Q_OBJECT
public:
    /// `interactive` false (screenshot mode): errors are only signalled, never shown in a
    /// dialog, and the recent-files list is left alone.
    explicit MainWindow(bool interactive = true, QWidget* parent = nullptr);
    ~MainWindow() override;

    /// Starts loading `path` (asynchronously). The current model stays until it succeeds.
    void openFile(const QString& path);
    /// The whole window as the user sees it, the 3D view included.
    QImage grabWindow();

    /// Mesh file extensions the readers accept (lower case, without dot).
    static const QStringList& meshSuffixes();

    /// The workspaces so far, in flow order; each raises its dock and picks the view's scene
    /// (Machine keeps the scene on screen: the toolpaths when there are some).
    enum class Workspace { Model, Plan, Toolpaths, Machine };
    void setWorkspace(Workspace workspace);
    PlanPanel* planPanel() const { return planPanel_; }
    /// Plans the open model with the Plan panel's parameters, in the background. Does
    /// nothing without a model or while one is loading. Emits planShown, planFailed or
    /// planCancelled when done (nothing when a newer model makes the result stale).
    void startPlan();
    bool planning() const { return planWorker_.busy(); }

    JobPanel* jobPanel() const { return jobPanel_; }
    MachinePanel* machinePanel() const { return machinePanel_; }
    /// Makes the toolpaths of the plan on screen with the Toolpaths panel's parameters,
    /// machine and post, in the background; without a plan, plans first with the Plan
    /// panel's parameters (planShown, then the job). Does nothing without a model, while
    /// one is loading, or while a plan or job runs. Emits jobShown, jobFailed or
    /// jobCancelled when done (planFailed / planCancelled when the plan it needs fails;
    /// nothing when a newer model or plan makes the result stale).
    void startJob();
    bool makingToolpaths() const { return jobWorker_.busy() || pendingJob_; }
    /// The job on screen (null before the first, or after a new model or plan).
    std::shared_ptr<const JobOutcome> job() const { return job_; }
    /// Writes the job on screen into `dir` (exportJobFolder: all or nothing). Returns "" or
    /// the error text (also shown in a dialog when interactive).
    QString exportJob(const QString& dir);

Q_SIGNALS:
    void modelShown(const QString& path);
    void openFailed(const QString& path, const QString& message);
    void planShown();
    void planFailed(const QString& message);
    void planCancelled();
    void jobShown();
    void jobFailed(const QString& message);
    void jobCancelled();

protected:
    void dragEnterEvent(QDragEnterEvent* event) override;
    void dropEvent(QDropEvent* event) override;
    void closeEvent(QCloseEvent* event) override;

private:
    void createActions();
    void showOpenDialog();
    void onLoaded(const std::shared_ptr<LoadedModel>& model);
    void onFailed(const QString& path, const QString& message);
    void onCancelled(const QString& path);
    void addRecent(const QString& path);
    void rebuildRecentMenu();
    void openRecent(const QString& path);
    QStringList recentFiles() const;
    void setRecentFiles(const QStringList& files);
    void showAbout();
    void onPlanFinished(const std::shared_ptr<PlanOutcome>& outcome);
    void onPlanFailed(const QString& message);
    void onPlanCancelled();
    void dropPlan();
    void runJobOnPlan();
    void onJobFinished(const std::shared_ptr<JobOutcome>& outcome);
    void onJobFailed(const QString& message);
    void onJobCancelled();
    void dropJob();
    void updateJobPanel();
    void showExportDialog();

    bool interactive_;
    MeshLoader loader_;
    std::shared_ptr<LoadedModel> model_;  ///< the model on screen (kept when a load fails)
    ModelView* view_;
    CheckPanel* panel_;
    QDockWidget* dock_;
    PlanWorker planWorker_;
    std::shared_ptr<PlanOutcome> plan_;  ///< the plan on screen (kept on cancel and on failure)
    std::uint64_t modelId_ = 0;          ///< bumped per model shown: plans of older models are stale
    PlanPanel* planPanel_;
    QDockWidget* planDock_;
    JobWorker jobWorker_;
    std::shared_ptr<JobOutcome> job_;   ///< the job on screen (kept on cancel and on failure)
    std::uint64_t planId_ = 0;          ///< bumped per plan shown or dropped: jobs of older plans are stale
    bool pendingJob_ = false;           ///< startJob() is waiting for the plan it needs
    std::string resourcesError_;        ///< why there is no resources folder ("" when found)
    JobPanel* jobPanel_;
    QDockWidget* jobDock_;
    MachinePanel* machinePanel_;
    QDockWidget* machineDock_;
    QAction* exportAction_ = nullptr;
    ProgressWidget* progress_;
    QLabel* statusFile_;
    QMenu* recentMenu_ = nullptr;
    QAction* edgesAction_ = nullptr;
    QAction* problemsAction_ = nullptr;
    QAction* yUpAction_ = nullptr;
};

} // namespace fresa::app
