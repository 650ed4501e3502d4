// Fresa — the worker-thread bookkeeping shared by MeshLoader, PlanWorker and JobWorker (PrusaSlicer's
// Job split, see ../shared/docs/ARCHITECTURE.md rule 5): one std::thread per request, each
// with its own QtProgress; a new request cancels the previous one, and the result of any
// request but the newest is stale and must be dropped on the UI thread.
// SPDX-License-Identifier: GPL-3.0-or-later
#pragma once

#include "gui/progress_widget.hpp"

#include <tbb/task_scheduler_observer.h>

#include <QMetaObject>
#include <QString>

#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <thread>
#include <vector>

namespace fresa::app {

/// The nice value of background work in the GUI process (the UI thread stays at 0).
inline constexpr int backgroundNice = 10;
/// Lowers the calling thread's CPU priority to backgroundNice (never raises it).
void lowerThisThreadsPriority();

/// While it lives on a worker thread: that thread and every TBB worker thread entering its
/// arena (its parallel loops) run at backgroundNice. The UI thread's event loop then wins
/// the CPU whenever it has something to do, however many cores the plan keeps busy.
class BackgroundPriority final : public tbb::task_scheduler_observer {
public:
    BackgroundPriority();
    ~BackgroundPriority() override;
    void on_scheduler_entry(bool isWorker) override;
};

/// Not thread-safe: every member is called on the owner's (UI) thread. Only the job
/// function runs on the worker thread; it gets the job's progress and request id and must
/// not touch the owner except to post the result back (QMetaObject::invokeMethod).
class BackgroundJobs {
public:
    /// Runs on the worker thread. Must not throw (catch everything and post it as a result).
    using Work = std::function<void(QtProgress& progress, std::uint64_t id)>;

    BackgroundJobs() = default;
    BackgroundJobs(const BackgroundJobs&) = delete;
    BackgroundJobs& operator=(const BackgroundJobs&) = delete;
    /// Cancels the current job and joins every thread. Joining is safe as long as a job only
    /// posts events and never waits for the owner's thread.
    ~BackgroundJobs();

    /// Joins finished threads, cancels the current job, then starts `work` on a new thread
    /// with a fresh progress and the next request id (ids start at 1). The new job is the
    /// current one; the returned progress is the one `work` reports into.
    std::shared_ptr<QtProgress> start(Work work);
    /// Joins finished threads and cancels the current job; its result (and that of every
    /// earlier job) becomes stale. Afterwards busy() is false.
    void invalidate();
    /// True when `id` is not the newest request (superseded by start() or invalidate()).
    bool isStale(std::uint64_t id) const { return id != generation_; }
    /// Call on the owner's thread when job `id` delivers its result. Returns false when the
    /// result is stale (drop it); otherwise marks the owner idle and returns true.
    bool finish(std::uint64_t id);
    /// True from start() until the current job's finish() (or invalidate()).
    bool busy() const { return active_ != 0; }

private:
    struct Job {
        std::thread thread;
        std::shared_ptr<std::atomic<bool>> done;
    };
    void reapFinishedJobs();

    std::vector<Job> jobs_;
    std::shared_ptr<QtProgress> currentProgress_;
    std::uint64_t generation_ = 0;  ///< id of the newest request; older results are stale
    std::uint64_t active_ = 0;      ///< generation still running, 0 when idle
};

/// How a job's work ended, as its owner reports it.
struct JobEnd {
    bool cancelled = false; ///< core::Cancelled was thrown (the user pressed Cancel)
    QString error;          ///< empty: success
};

/// Runs `body` on the worker thread and turns what it throws into a JobEnd: core::Cancelled
/// -> cancelled; core::Error -> its message (it names the file, line or parameter);
/// std::bad_alloc -> `outOfMemory`; any other std::exception -> `otherPrefix` + its what().
JobEnd runGuarded(const std::function<void()>& body, const QString& outOfMemory, const QString& otherPrefix);

/// Posts a job's end to the owner's (UI) thread: dropped when the request is stale or the
/// owner is gone; else the owner emits cancelled(), failed(error) or finished(outcome).
template <class Owner, class Outcome>
void postJobEnd(Owner* owner, BackgroundJobs& jobs, std::uint64_t generation, std::shared_ptr<Outcome> outcome,
                JobEnd end)
{
    QMetaObject::invokeMethod(
        owner,
        [owner, &jobs, outcome = std::move(outcome), end = std::move(end), generation] {
            if (!jobs.finish(generation)) return; // superseded or invalidated
            if (end.cancelled)
                Q_EMIT owner->cancelled();
            else if (!end.error.isEmpty())
                Q_EMIT owner->failed(end.error);
            else
                Q_EMIT owner->finished(outcome);
        },
        Qt::QueuedConnection);
}

} // namespace fresa::app
