// SPDX-License-Identifier: GPL-3.0-or-later
#include "gui/plan_worker.hpp"

#include "fresa/core/error.hpp"

#include <QMetaObject>

#include <chrono>
#include <exception>
#include <new>

namespace fresa::app {

PlanWorker::PlanWorker(QObject* parent) : QObject(parent) {}

// jobs_ cancels the current run and joins every thread; the workers only post events.
PlanWorker::~PlanWorker() = default;

void PlanWorker::invalidate() { jobs_.invalidate(); }

std::shared_ptr<QtProgress> PlanWorker::run(std::shared_ptr<const core::Mesh> model, std::uint64_t modelId,
                                            const cam::PlanParams& params)
{
    return jobs_.start([this, model = std::move(model), modelId, params](QtProgress& progress,
                                                                         std::uint64_t generation) {
        auto outcome = std::make_shared<PlanOutcome>();
        outcome->params = params;
        outcome->modelId = modelId;
        const auto start = std::chrono::steady_clock::now();
        const JobEnd end = runGuarded(
            [&] {
                outcome->plan = cam::runPlan(*model, params, progress);
                outcome->segmentation = cam::segmentationMesh(outcome->plan);
            },
            QStringLiteral("not enough memory to plan this model; try fewer axis candidates or side "
                           "directions, or a simpler model"),
            QStringLiteral("planning failed: "));
        outcome->seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();

        postJobEnd(this, jobs_, generation, outcome, end);
    });
}

} // namespace fresa::app
