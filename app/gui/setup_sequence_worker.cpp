// SPDX-License-Identifier: GPL-3.0-or-later
#include "gui/setup_sequence_worker.hpp"

#include "gui/plan_worker.hpp"

#include "fresa/cam/job.hpp"

#include <chrono>

namespace fresa::app {

SetupSequenceWorker::SetupSequenceWorker(QObject* parent) : QObject(parent) {}

SetupSequenceWorker::~SetupSequenceWorker() = default;

void SetupSequenceWorker::invalidate() { jobs_.invalidate(); }

std::shared_ptr<QtProgress> SetupSequenceWorker::run(std::shared_ptr<const PlanOutcome> plan, std::uint64_t planId,
                                                   const cam::FabricationParams& params, const QString& modelFile)
{
    const std::string file = modelFile.toStdString();
    return jobs_.start([this, plan = std::move(plan), planId, params, file](QtProgress& progress, std::uint64_t generation) {
        auto outcome = std::make_shared<SetupSequenceOutcome>();
        outcome->params = params;
        outcome->planId = planId;
        outcome->stockLength = plan->params.prepare.stockLength;
        const auto start = std::chrono::steady_clock::now();
        const JobEnd end = runGuarded(
            [&] {
                const cam::JobPlan jobPlan = cam::jobPlanFrom(plan->plan, plan->params, cam::PlanSource{file, ""});
                outcome->fabrication = cam::runFabrication(jobPlan, params, progress);
            },
            QStringLiteral("not enough memory for the setups' booleans; try a coarser resolution"),
            QStringLiteral("the fabrication sequence failed: "));
        outcome->seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
        postJobEnd(this, jobs_, generation, outcome, end);
    });
}

} // namespace fresa::app
