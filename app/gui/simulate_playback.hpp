// Fresa — the Simulate workspace's playback: a coarse tri-dexel stock (cam::DexelStock) in
// a thread of its own, advanced along the job's canonical moves (SimulationInput, the move
// pipeline verification uses) to the position the UI asks for, and re-meshed for display at
// most a few times a second. Seeking backwards restarts from the snapshot taken when the
// stock first reached the start of that setup.
// SPDX-License-Identifier: GPL-3.0-or-later
#pragma once

#include "gui/simulate_worker.hpp"

#include "fresa/cam/dexel_stock.hpp"
#include "fresa/core/mesh.hpp"

#include <QObject>
#include <QString>

#include <condition_variable>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <mutex>
#include <optional>
#include <thread>

namespace fresa::app {

/// The stock as it is after `position` steps.
struct PlaybackFrame {
    std::size_t position = 0;   ///< steps done (SimulationInput::steps)
    core::Mesh stock;           ///< stock frame, mm (DexelStock::mesh at the playback cell)
    double volume = 0.0;        ///< mm^3, DexelStock::volume()
    double meshSeconds = 0.0;   ///< wall-clock time of that re-mesh
    std::uint64_t generation = 0;
};

struct PlaybackParams {
    double resolution = 0.5;    ///< mm, ray spacing of the playback stock (coarse: it is re-meshed live)
    /// Shortest time between two re-meshes while the stock advances, s (5 a second). A
    /// position reached and left alone is always meshed.
    double minMeshInterval = 0.2;
};

/// Not thread-safe: every member is called on the UI thread.
class PlaybackWorker final : public QObject {
    Q_OBJECT
public:
    explicit PlaybackWorker(QObject* parent = nullptr);
    /// Stops and joins the thread.
    ~PlaybackWorker() override;

    /// A new job (or new parameters): the stock becomes the job's uncut cylinder at
    /// params.resolution (a bad resolution comes back as failed()), at position 0, and a
    /// frame of it follows. Null `input` stops the playback (nothing more is emitted).
    void start(std::shared_ptr<const SimulationInput> input, const PlaybackParams& params);
    void stop() { start(nullptr, {}); }
    /// Asks for the stock after `position` steps (clamped to steps.size()). Frames follow
    /// while it gets there and one when it has; a newer seek replaces an older one.
    void seek(std::size_t position);
    /// The last position asked for.
    std::size_t target() const { return target_; }
    bool running() const { return input_ != nullptr; }

Q_SIGNALS:
    /// The stock at frame->position (only frames of the current start() arrive).
    void frame(std::shared_ptr<const fresa::app::PlaybackFrame> frame);
    void failed(const QString& message);

private:
    void loop();

    std::shared_ptr<const SimulationInput> input_;  ///< UI thread's copy
    std::size_t target_ = 0;

    // Shared with the thread (under mutex_).
    std::mutex mutex_;
    std::condition_variable wake_;
    bool quit_ = false;
    struct Request {
        std::shared_ptr<const SimulationInput> input;
        PlaybackParams params;
        std::uint64_t generation = 0;
    };
    std::optional<Request> restart_;   ///< a start() the thread has not picked up yet
    std::size_t sharedTarget_ = 0;
    std::uint64_t generation_ = 0;     ///< UI thread: of the last start()
    std::thread thread_;
};

} // namespace fresa::app
