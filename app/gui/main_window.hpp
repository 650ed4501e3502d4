// Fresa — the main window: menus, the 3D view, the "Mesh check", "Plan", "Toolpaths" and
// "Machine" docks (tabbed, one per workspace), recent files, drag and drop, and the status
// bar. Loading runs in MeshLoader's worker thread, planning in PlanWorker's, the toolpaths
// in JobWorker's, the controller link in MachineWorker's.
// SPDX-License-Identifier: GPL-3.0-or-later
#pragma once

#include "cli/project.hpp"
#include "gui/mesh_loader.hpp"
#include "gui/job_worker.hpp"
#include "gui/param_editors.hpp"
#include "gui/setup_sequence_worker.hpp"
#include "gui/plan_worker.hpp"

#include <QMainWindow>
#include <QStringList>

#include <array>
#include <memory>
#include <optional>

class QAction;
class QToolBar;
class QUndoStack;
class QDockWidget;
class QLabel;
class QMenu;

namespace fresa::app {

class CheckPanel;
class ComposePanel;
class JobPanel;
class MachinePanel;
class ModelView;
class PlanPanel;
class SimulatePanel;
class ProgressWidget;

class MainWindow final : public QMainWindow {
    Q_OBJECT
public:
    /// `interactive` false (screenshot mode): errors are only signalled, never shown in a
    /// dialog, and the recent-files list is left alone.
    explicit MainWindow(bool interactive = true, QWidget* parent = nullptr);
    ~MainWindow() override;

    /// Starts loading `path` (asynchronously): a mesh, a `.fresa` project (openProject), or a
    /// rigged character (characterSuffixes), which goes to the Compose workspace.
    /// The current model stays until it succeeds.
    void openFile(const QString& path);
    /// Opens a project (cli/project.hpp): its parameters go into the panels at once (not
    /// into the undo history), its model loads, then its plan and toolpaths are recomputed
    /// from the parameters they were made with and checked against the saved fingerprints;
    /// a saved verification of that same job is read back into the Simulate workspace.
    /// Emits projectRestored when all of that is done, or openFailed (nothing changes) when
    /// the file cannot be read.
    void openProject(const QString& path);
    /// Saves the project to `path` (.fresa): parameters, the model reference and its units
    /// choice, the workspace, and the plan, job and verification folders beside it
    /// (<path>.d), all or nothing. Returns "" or the
    /// error (also shown in a dialog when interactive). The undo history becomes clean.
    QString saveProject(const QString& path);
    /// The project file on screen ("" before the first save or open).
    QString projectFile() const { return projectFile_; }
    /// Unsaved parameter edits or results since the last save or open.
    bool projectModified() const;
    QUndoStack* undoStack() const { return undo_; }
    /// The whole window as the user sees it, the 3D view included.
    QImage grabWindow();

    /// Mesh file extensions the readers accept (lower case, without dot).
    static const QStringList& meshSuffixes();
    /// Rigged-character extensions the Compose workspace loads (gltf, glb, fbx, x, dae).
    static const QStringList& characterSuffixes();
    static bool isCharacterFile(const QString& path);

    /// The workspaces, in flow order (the mode bar's order); each raises its dock and picks
    /// the view's scene (Machine keeps the scene on screen: the toolpaths when there are some).
    /// Compose comes first: a designer composes a figurine, then it is planned like any model.
    enum class Workspace { Compose, Model, Plan, Toolpaths, Simulate, Machine };
    static constexpr int workspaceCount = 6;
    void setWorkspace(Workspace workspace);
    Workspace workspace() const { return workspace_; }
    /// "compose", "model", "plan", "toolpaths", "simulate", "machine".
    static const char* workspaceName(Workspace workspace);
    static std::optional<Workspace> workspaceFromName(const std::string& name);
    PlanPanel* planPanel() const { return planPanel_; }
    /// The fabrication sequence of the plan on screen (null before "Compute setups").
    std::shared_ptr<const SetupSequenceOutcome> fabrication() const { return fabrication_; }
    ModelView* view() const { return view_; }
    /// Plans the open model with the Plan panel's parameters, in the background. Does
    /// nothing without a model or while one is loading. Emits planShown, planFailed or
    /// planCancelled when done (nothing when a newer model makes the result stale).
    void startPlan();
    bool planning() const { return planWorker_.busy(); }

    JobPanel* jobPanel() const { return jobPanel_; }
    MachinePanel* machinePanel() const { return machinePanel_; }
    SimulatePanel* simulatePanel() const { return simulatePanel_; }
    ComposePanel* composePanel() const { return composePanel_; }
    /// Shows `mesh` (the Compose workspace's fabrication mesh) as the model, named `name`
    /// (".stl" added), as if it had been opened: a new project starts; the Plan workspace
    /// is raised. Nothing is written to disk.
    void showComposedModel(const core::Mesh& mesh, const QString& name);
    CheckPanel* checkPanel() const { return panel_; }
    /// The model on screen (after a units choice, rescaled), or null.
    std::shared_ptr<const LoadedModel> model() const { return model_; }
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
    /// The setups of the plan on screen were computed (PlanPanel's setup list is filled).
    void fabricationShown();
    void planFailed(const QString& message);
    void planCancelled();
    void jobShown();
    void jobFailed(const QString& message);
    void jobCancelled();
    /// openProject finished: `same` when the recomputed plan and job match the saved
    /// fingerprints (or the project had none); `notes` says what differs or failed.
    void projectRestored(bool same, const QString& notes);
    void projectSaved(const QString& path);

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
    void loadModel(const QString& absolute);
    void showSaveDialog();
    void saveOrAsk();
    void pushEdit(int panelId, const std::vector<ParamChange>& changes);
    void updateModified();
    void startPlanWith(const cam::PlanParams& params, const QString& label = {});
    bool makeJobRequest(JobRequest& request, const std::string& machineName, const std::optional<gcode::Dialect>& post,
                        const std::map<std::string, std::string>* jobValues);
    void continueRestore();
    void finishRestore(const QString& failure = {});
    /// The fabrication sequence (A.3.5) of the plan on screen, in the background.
    void startFabrication();
    void showSetupPreview(int index);
    /// Reads the project's verify/ into the Simulate panel when the recomputed job is the
    /// saved one (`jobSame`); otherwise, or when it cannot be read, a note says why.
    void restoreVerification(bool jobSame);
    void writeProjectResults(Project& project, const std::filesystem::path& file);
    void workspaceShown(Workspace workspace);
    void applyUnits(double fileToMillimetres);

    bool interactive_;
    MeshLoader loader_;
    std::shared_ptr<LoadedModel> model_;  ///< the model on screen (kept when a load fails)
    std::shared_ptr<const LoadedModel> asRead_;  ///< the model as read (before a units choice)
    ModelView* view_;
    CheckPanel* panel_;
    QDockWidget* dock_;
    PlanWorker planWorker_;
    SetupSequenceWorker setupWorker_;
    std::shared_ptr<const SetupSequenceOutcome> fabrication_;  ///< the setups of plan_ (Plan workspace)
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
    SimulatePanel* simulatePanel_;
    QDockWidget* simulateDock_;
    MachinePanel* machinePanel_;
    QDockWidget* machineDock_;
    ComposePanel* composePanel_;
    QDockWidget* composeDock_;
    QAction* exportAction_ = nullptr;
    ProgressWidget* progress_;
    QLabel* statusFile_;
    QMenu* recentMenu_ = nullptr;
    QAction* edgesAction_ = nullptr;
    QAction* problemsAction_ = nullptr;
    QAction* yUpAction_ = nullptr;

    QUndoStack* undo_;
    QString projectFile_;
    bool resultsChanged_ = false;   ///< a plan or job shown since the last save or open
    /// What openProject still has to restore (model, then plan, then job).
    struct Restore {
        Project project;
        QString file;
        QStringList notes;
        bool same = true;
    };
    std::optional<Restore> restore_;
    Workspace workspace_ = Workspace::Model;
    QToolBar* modeBar_ = nullptr;
    std::array<QAction*, workspaceCount> modeActions_{};
};

} // namespace fresa::app
