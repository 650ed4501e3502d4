// Fresa — runs the fabrication sequence (seed A.3.5, cam::runFabrication: per setup its stock and target by exact booleans) of the plan on screen off the UI thread.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// The same split as PlanWorker: the worker never touches widgets, the result comes back on
// the UI thread, and the result of a request that a newer one or invalidate() superseded
// is dropped.
#pragma once

#include "fresa/cam/fabrication.hpp"
#include "gui/background_jobs.hpp"
#include "gui/progress_widget.hpp"

#include <QObject>
#include <QString>

#include <cstdint>
#include <memory>

namespace fresa::app {

struct PlanOutcome;

/// A finished fabrication sequence of one plan.
struct SetupSequenceOutcome {
    cam::Fabrication fabrication;
    cam::FabricationParams params;
    double stockLength = 0;       ///< mm, of the plan's stock (the view centres the side setups with it)
    std::uint64_t planId = 0;     ///< the `planId` passed to run()
    double seconds = 0.0;         ///< wall-clock time
};

class SetupSequenceWorker final : public QObject {
    Q_OBJECT
public:
    explicit SetupSequenceWorker(QObject* parent = nullptr);
    ~SetupSequenceWorker() override;  ///< cancels and joins

    /// Starts cam::runFabrication(cam::jobPlanFrom(plan)) with `params` in a worker thread
    /// (an earlier run is cancelled). `modelFile` names the model for the job plan. Exactly
    /// one of finished/failed/cancelled follows, unless a newer run() or invalidate()
    /// supersedes it.
    std::shared_ptr<QtProgress> run(std::shared_ptr<const PlanOutcome> plan, std::uint64_t planId,
                                    const cam::FabricationParams& params, const QString& modelFile);
    void invalidate();
    bool busy() const { return jobs_.busy(); }

Q_SIGNALS:
    void finished(std::shared_ptr<fresa::app::SetupSequenceOutcome> outcome);
    void failed(const QString& message);
    void cancelled();

private:
    BackgroundJobs jobs_;
};

} // namespace fresa::app
