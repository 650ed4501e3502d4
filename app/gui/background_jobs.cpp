// SPDX-License-Identifier: GPL-3.0-or-later
#include "gui/background_jobs.hpp"

#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>

#include "fresa/core/error.hpp"
#include "fresa/core/progress.hpp"

#include <new>

#include <utility>

namespace fresa::app {

BackgroundJobs::~BackgroundJobs()
{
    if (currentProgress_) currentProgress_->requestCancel();
    for (auto& job : jobs_)
        if (job.thread.joinable()) job.thread.join();
}

void BackgroundJobs::reapFinishedJobs()
{
    std::erase_if(jobs_, [](Job& job) {
        if (!job.done->load()) return false;
        job.thread.join();
        return true;
    });
}

void lowerThisThreadsPriority()
{
    // Linux keeps a nice value per thread (setpriority on the thread id); raising it needs no
    // privilege. Failure only means the work competes with the UI as before.
    const auto tid = static_cast<id_t>(::syscall(SYS_gettid));
    const int now = ::getpriority(PRIO_PROCESS, tid);
    if (now < backgroundNice) (void)::setpriority(PRIO_PROCESS, tid, backgroundNice);
}

BackgroundPriority::BackgroundPriority()
{
    lowerThisThreadsPriority();
    observe(true);  // this thread's arena: the TBB workers that run its loops
}

BackgroundPriority::~BackgroundPriority() { observe(false); }

void BackgroundPriority::on_scheduler_entry(bool isWorker)
{
    if (isWorker) lowerThisThreadsPriority();
}

std::shared_ptr<QtProgress> BackgroundJobs::start(Work work)
{
    reapFinishedJobs();
    if (currentProgress_) currentProgress_->requestCancel();
    auto progress = std::make_shared<QtProgress>();
    currentProgress_ = progress;
    const std::uint64_t id = ++generation_;
    active_ = id;
    auto done = std::make_shared<std::atomic<bool>>(false);
    std::thread thread([work = std::move(work), progress, id, done] {
        // Background work yields the CPU to the UI thread (issue 7: the UI stays responsive
        // while planning on a 2-core machine): this thread, and every TBB worker that joins
        // its parallel loops, runs at a lower priority.
        BackgroundPriority lower;
        work(*progress, id);
        done->store(true);
    });
    jobs_.push_back({std::move(thread), std::move(done)});
    return progress;
}

void BackgroundJobs::invalidate()
{
    reapFinishedJobs();
    if (currentProgress_) currentProgress_->requestCancel();
    currentProgress_.reset();
    ++generation_;  // whatever is still running delivers into the void
    active_ = 0;
}

bool BackgroundJobs::finish(std::uint64_t id)
{
    if (isStale(id)) return false;
    active_ = 0;
    currentProgress_.reset();
    return true;
}

JobEnd runGuarded(const std::function<void()>& body, const QString& outOfMemory, const QString& otherPrefix)
{
    JobEnd end;
    try {
        body();
    } catch (const core::Cancelled&) {
        end.cancelled = true;
    } catch (const core::Error& e) {
        end.error = QString::fromStdString(e.what());
    } catch (const std::bad_alloc&) {
        end.error = outOfMemory;
    } catch (const std::exception& e) {
        end.error = otherPrefix + QString::fromStdString(e.what());
    }
    return end;
}

} // namespace fresa::app
