// Fresa — runs cam::runJob off the UI thread for the Toolpaths workspace (the same split as
// PlanWorker: the worker never touches widgets, the result is handed over on the UI thread,
// and the result of a request that a newer request or invalidate() superseded is dropped).
// SPDX-License-Identifier: GPL-3.0-or-later
#pragma once

#include "fresa/cam/job.hpp"
#include "fresa/gcode/post.hpp"
#include "fresa/machine/profile.hpp"
#include "fresa/machine/tool_library.hpp"
#include "gui/background_jobs.hpp"
#include "gui/plan_worker.hpp"
#include "gui/progress_widget.hpp"

#include <QObject>
#include <QString>

#include <cstdint>
#include <memory>
#include <string>

namespace fresa::app {

/// What a job run needs besides the plan: the panel's parameters and choices.
struct JobRequest {
    cam::JobParams params;
    machine::MachineProfile machine;
    machine::ToolLibrary tools;
    gcode::Dialect dialect = gcode::Dialect::Uccnc;  ///< post for the export
};

/// A finished job and everything the view and the export need.
struct JobOutcome {
    cam::Job job;
    cam::JobPlan plan;            ///< what the job was made from (model mm, stock, charts)
    std::shared_ptr<const PlanOutcome> planOutcome;  ///< the plan itself (exported beside the job)
    cam::PlanSource source;       ///< the model file and its sha256 ("" when unreadable)
    JobRequest request;           ///< the parameters, machine, tools and dialect it ran with
    std::uint64_t planId = 0;     ///< the `planId` passed to run()
    double seconds = 0.0;         ///< wall-clock time of jobPlanFrom + runJob
};

class JobWorker final : public QObject {
    Q_OBJECT
public:
    explicit JobWorker(QObject* parent = nullptr);
    /// Cancels the running job and waits for its thread.
    ~JobWorker() override;

    /// Starts, in a worker thread, cam::jobPlanFrom(plan->plan, plan->params, {modelFile,
    /// sha256 of modelFile}) then cam::runJob, and cancels any earlier run. `plan` stays
    /// alive (shared_ptr) and must not change while the run lasts. `modelFile` is the model
    /// the plan was made from (its sha256 goes into job.json; an unreadable file gives an
    /// empty hash, not a failure). `planId` identifies the plan the caller had on screen;
    /// it comes back in the outcome. Exactly one of finished/failed/cancelled is emitted
    /// later for this request, unless a newer run() or invalidate() supersedes it first.
    std::shared_ptr<QtProgress> run(std::shared_ptr<const PlanOutcome> plan, const std::string& modelFile,
                                    std::uint64_t planId, const JobRequest& request);
    /// The input changed (a new model or plan): cancels the running job and drops its result.
    void invalidate();
    bool busy() const { return jobs_.busy(); }

Q_SIGNALS:
    void finished(std::shared_ptr<fresa::app::JobOutcome> outcome);
    /// A user-facing message (core::InputError text, or what else went wrong).
    void failed(const QString& message);
    void cancelled();

private:
    BackgroundJobs jobs_;  ///< its destructor cancels and joins the runs
};

/// The colour the 3D view draws operation `index` of a setup in (its cut moves; ramps are
/// lighter, links duller, rapids grey and dashed), also the swatch in the Toolpaths panel:
/// well-separated saturated hues, roughing orange first, none of them grey.
core::Rgba operationColour(std::size_t index);

/// Writes the job folder into `dir` as `fresa job MODEL -o DIR` does: the plan in DIR/plan
/// (cam::writePlan) and cam::writeJob's NN-<setup>.<ext>, job.json and setup-sheet.html,
/// with outcome.request's dialect and machine. All or nothing: everything is written
/// into a fresh temporary folder beside `dir` first and only moved into `dir` (created if
/// needed) when every file was written; files of the same names already in `dir` are
/// replaced, others are left alone. Throws core::InputError (e.g. a side setup for GRBL 1.1,
/// which has no A axis) or core::OutputError; `dir` is then unchanged.
void exportJobFolder(const JobOutcome& outcome, const std::filesystem::path& dir);

} // namespace fresa::app
