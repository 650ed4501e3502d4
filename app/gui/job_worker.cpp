// SPDX-License-Identifier: GPL-3.0-or-later
#include "gui/job_worker.hpp"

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
    namespace fs = std::filesystem;
    const fs::path target = fs::absolute(dir).lexically_normal();
    fs::path parent = target.parent_path();
    std::error_code ec;
    fs::create_directories(parent, ec);
    if (ec) throw core::OutputError(parent, "cannot create the folder: " + ec.message());
    // A fresh staging folder beside the target (same file system, so the moves are renames).
    fs::path staging;
    for (int attempt = 0;; ++attempt) {
        // Built by appending: GCC 12 warns (-Wrestrict, a false positive) on "." + string.
        std::string name(1, '.');
        name.append(target.filename().string()).append(".export-").append(std::to_string(::getpid()));
        name.append("-").append(std::to_string(attempt));
        staging = parent / name;
        if (fs::create_directory(staging, ec)) break;
        if (ec || attempt > 100) throw core::OutputError(staging, "cannot create a temporary folder: " + ec.message());
    }
    struct Cleanup {
        fs::path path;
        ~Cleanup()
        {
            std::error_code ignored;
            if (!path.empty()) fs::remove_all(path, ignored);
        }
    } cleanup{staging};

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

    // Everything is written: move it into place, in one rename when the folder is new.
    if (!fs::exists(target)) {
        fs::rename(staging, target, ec);
        if (!ec) {
            cleanup.path.clear();
            return;
        }
    }
    fs::create_directories(target, ec);
    if (ec) throw core::OutputError(target, "cannot create the folder: " + ec.message());
    for (const fs::directory_entry& entry : fs::directory_iterator(staging)) {
        const fs::path to = target / entry.path().filename();
        if (entry.is_directory()) {
            // rename() cannot replace a non-empty folder: take the old one out of the way.
            if (fs::exists(to)) fs::remove_all(to, ec);
            if (ec) throw core::OutputError(to, "cannot replace the folder: " + ec.message());
        }
        fs::rename(entry.path(), to, ec);
        if (ec) throw core::OutputError(to, "cannot move the exported file into place: " + ec.message());
    }
}

} // namespace fresa::app
