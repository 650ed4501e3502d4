// SPDX-License-Identifier: GPL-3.0-or-later
#include "gui/job_worker.hpp"

#include "gui/staged_folder.hpp"

#include "fresa/core/error.hpp"
#include "fresa/core/hash.hpp"

#include <QMetaObject>

#include <chrono>
#include <exception>
#include <new>
#include <system_error>
#include <unistd.h>

namespace fresa::app {

JobWorker::JobWorker(QObject* parent) : QObject(parent) {}

// jobs_ cancels the current run and joins every thread; the workers only post events.
JobWorker::~JobWorker() = default;

void JobWorker::invalidate() { jobs_.invalidate(); }

std::shared_ptr<QtProgress> JobWorker::run(std::shared_ptr<const PlanOutcome> plan, const std::string& modelFile,
                                           std::uint64_t planId, const JobRequest& request)
{
    return jobs_.start([this, plan = std::move(plan), modelFile, planId, request](QtProgress& progress,
                                                                                std::uint64_t generation) {
        auto outcome = std::make_shared<JobOutcome>();
        outcome->request = request;
        outcome->planId = planId;
        outcome->planOutcome = plan;
        const auto start = std::chrono::steady_clock::now();
        const JobEnd end = runGuarded(
            [&] {
                outcome->source.file = modelFile;
                try {
                    outcome->source.sha256 = core::sha256File(modelFile);
                } catch (const core::InputError&) {
                    // The model file went away since it was opened: the job is still right for
                    // the model in memory; job.json just cannot name its hash.
                }
                progress.report(0.0, "preparing the job");
                outcome->plan = cam::jobPlanFrom(plan->plan, plan->params, outcome->source);
                outcome->job = cam::runJob(outcome->plan, request.params, request.machine, request.tools, progress);
            },
            QStringLiteral("not enough memory for this job; try a coarser grid cell or rest resolution"),
            QStringLiteral("making the toolpaths failed: "));
        outcome->seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();

        postJobEnd(this, jobs_, generation, outcome, end);
    });
}

core::Rgba operationColour(std::size_t index)
{
    // Orange (roughing comes first in every setup), then cyan, magenta, lime, gold, violet,
    // red, teal: distinct on the clay model and on the dark-to-light background.
    static const core::Rgba palette[] = {{245, 140, 30, 255}, {40, 200, 235, 255}, {235, 70, 200, 255},
                                         {130, 225, 60, 255}, {250, 215, 40, 255}, {150, 110, 250, 255},
                                         {235, 60, 60, 255},  {40, 190, 150, 255}};
    return palette[index % (sizeof palette / sizeof palette[0])];
}

void exportJobFolder(const JobOutcome& outcome, const std::filesystem::path& dir)
{
    StagedFolder staged(dir, "export");
    const std::filesystem::path& staging = staged.path();

    // The plan beside the job, as `fresa job MODEL -o DIR` leaves it (`fresa verify` reads
    // the model from it).
    cam::JobPlan plan = outcome.plan;
    if (outcome.planOutcome) {
        cam::writePlan(outcome.planOutcome->plan, outcome.planOutcome->params, outcome.source, staging / "plan");
        plan.planSha256 = core::sha256File(staging / "plan" / "plan.json");
        plan.planDir = "plan";
    }
    const JobRequest& r = outcome.request;
    cam::writeJob(outcome.job, plan, r.params, r.dialect, r.machine, staging);

    // Everything is written: move it into place (other files in the folder stay).
    staged.commit(StagedFolder::Existing::Merge);
}

} // namespace fresa::app
