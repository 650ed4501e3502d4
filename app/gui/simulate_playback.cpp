// SPDX-License-Identifier: GPL-3.0-or-later
#include "gui/simulate_playback.hpp"

#include "fresa/core/error.hpp"

#include <QMetaObject>

#include <algorithm>
#include <chrono>
#include <exception>
#include <vector>

namespace fresa::app {

PlaybackWorker::PlaybackWorker(QObject* parent) : QObject(parent)
{
    thread_ = std::thread([this] { loop(); });
}

PlaybackWorker::~PlaybackWorker()
{
    {
        std::lock_guard lock(mutex_);
        quit_ = true;
    }
    wake_.notify_all();
    thread_.join();
}

void PlaybackWorker::start(std::shared_ptr<const SimulationInput> input, const PlaybackParams& params)
{
    input_ = input;
    target_ = 0;
    {
        std::lock_guard lock(mutex_);
        restart_ = Request{std::move(input), params, ++generation_};
        sharedTarget_ = 0;
    }
    wake_.notify_all();
}

void PlaybackWorker::seek(std::size_t position)
{
    if (!input_) return;
    target_ = std::min(position, input_->steps.size());
    {
        std::lock_guard lock(mutex_);
        sharedTarget_ = target_;
    }
    wake_.notify_all();
}

void PlaybackWorker::loop()
{
    using Clock = std::chrono::steady_clock;
    std::shared_ptr<const SimulationInput> in;
    PlaybackParams params;
    std::uint64_t generation = 0;
    std::optional<cam::DexelStock> stock;
    std::vector<std::optional<cam::DexelStock>> snapshots;  ///< per setup: the stock before its first step
    std::size_t current = 0;
    bool dirty = false;
    Clock::time_point lastMesh{};

    const auto post = [this](auto function) { QMetaObject::invokeMethod(this, std::move(function), Qt::QueuedConnection); };
    const auto fail = [&](const std::string& message) {
        post([this, generation, text = QString::fromStdString(message)] {
            if (generation == generation_) Q_EMIT failed(text);
        });
        in.reset();
        stock.reset();
        dirty = false;
    };
    const auto meshAndPost = [&] {
        const auto t0 = Clock::now();
        auto f = std::make_shared<PlaybackFrame>();
        core::NullProgress quiet;
        f->stock = stock->mesh(stock->resolution(), quiet);
        f->volume = stock->volume();
        f->position = current;
        f->generation = generation;
        lastMesh = Clock::now();
        f->meshSeconds = std::chrono::duration<double>(lastMesh - t0).count();
        dirty = false;
        post([this, f = std::shared_ptr<const PlaybackFrame>(std::move(f))] {
            if (f->generation == generation_) Q_EMIT frame(f);
        });
    };
    const auto interval = [&] { return std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(params.minMeshInterval)); };

    for (;;) {
        std::size_t target = 0;
        {
            std::unique_lock lock(mutex_);
            const auto pending = [&] { return quit_ || restart_.has_value() || (in && sharedTarget_ != current); };
            // A changed stock left alone is meshed when its interval is over.
            if (dirty) wake_.wait_until(lock, lastMesh + interval(), pending);
            else wake_.wait(lock, pending);
            if (quit_) return;
            if (restart_) {
                Request r = std::move(*restart_);
                restart_.reset();
                lock.unlock();
                in = std::move(r.input);
                params = r.params;
                generation = r.generation;
                stock.reset();
                snapshots.clear();
                current = 0;
                dirty = false;
                if (!in) continue;
                try {
                    stock = cam::DexelStock::cylinder(in->input.stockDiameter, in->input.stockLength, params.resolution);
                } catch (const std::exception& e) {
                    fail(e.what());
                    continue;
                }
                snapshots.resize(in->input.setups.size());
                dirty = true;
                lastMesh = {};  // the uncut stock is shown at once
                continue;
            }
            if (!in) continue;
            target = std::min(sharedTarget_, in->steps.size());
        }
        if (target < current) {
            // Back to the start of the setup that `target` is in, then forward.
            const int s = in->setupAt(target);
            stock = *snapshots[static_cast<std::size_t>(s)];
            current = in->setupFirstStep[static_cast<std::size_t>(s)];
            dirty = true;
        }
        bool interrupted = false;
        try {
            while (current < target && !interrupted) {
                for (std::size_t s = 0; s < snapshots.size(); ++s)
                    if (in->setupFirstStep[s] == current && !snapshots[s]) snapshots[s] = *stock;
                const SimulationStep& step = in->steps[current];
                const cam::VerifySetup& setup = in->input.setups[static_cast<std::size_t>(step.setup)];
                for (std::size_t m = step.firstMove; m < step.endMove; ++m) cutSimulationMove(*stock, *in, setup, in->moves[m]);
                ++current;
                dirty = true;
                if ((current & 31) == 0) {
                    if (Clock::now() - lastMesh >= interval()) meshAndPost();
                    std::lock_guard lock(mutex_);
                    interrupted = quit_ || restart_.has_value() || sharedTarget_ != target;
                }
            }
            if (!interrupted && current == target && dirty && Clock::now() - lastMesh >= interval()) meshAndPost();
        } catch (const std::exception& e) {
            fail(e.what());
        }
    }
}

} // namespace fresa::app
