// Fresa — the simulated controller served on a pseudo-terminal or a loopback TCP port.
//
// SPDX-License-Identifier: GPL-3.0-or-later
//
// SimServer runs a SimGrbl (sim_grbl.hpp) on its own thread and pumps bytes between it and
// a link a real sender can open:
// - Pty: a pseudo-terminal pair (posix_openpt/grantpt/unlockpt); a sender opens the slave
//   path (ptyPath(), e.g. "/dev/pts/5") like a serial port. The master is put in raw mode,
//   which configures the slave, so bytes are never echoed or translated;
// - Tcp: a listener on 127.0.0.1 only (port 0 = an ephemeral port, see tcpPort()); one
//   sender at a time, a second one is told "[MSG:busy]" and closed.
// The simulated controller runs in real time: its clock advances by the wall-clock time
// between pump steps (times SimGrblConfig::speedup for motion).
//
// Link rate: a pty (or loopback socket) moves bytes as fast as the kernel copies them, a
// real UART at B baud with 8N1 framing moves B / 10 bytes/s. With linkBytesPerSecond > 0
// the pump paces both directions to that rate like a UART does (a token bucket refilled
// from the wall clock, holding at most max(16 bytes, 2 ms worth) so bursts stay UART-
// sized): the controller receives at most that many bytes per second, and its replies
// reach the sender no faster either. Bytes the pump has not taken yet wait in the kernel's
// pty/socket buffer, as they would wait in the sender's UART FIFO.
//
// Like an Arduino-based GRBL whose DTR line resets it when the port opens, the controller
// is soft-reset (and prints its welcome banner) whenever a sender connects; its output is
// discarded while nobody is connected.
//
// Unplug: unplug() (or the SimGrblConfig::disconnectAfterLines fault) closes the pty master
// or the client socket mid-job, so the sender sees a hang-up. replug() brings the link
// back (a new pty path; for TCP the listener stays, the next sender is accepted) with the
// controller reset as after a power cycle.
#pragma once

#include "fresa/machine/sim_grbl.hpp"

#include <atomic>
#include <chrono>
#include <cstddef>
#include <functional>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

namespace fresa::machine {

struct SimServerOptions {
    enum class Link { Pty, Tcp };
    Link link = Link::Pty;
    int tcpPort = 0;           ///< Tcp only: 0 = any free port, else 1..65535 on 127.0.0.1
    SimGrblConfig controller;  ///< the simulated controller's setup and faults
    bool resetOnConnect = true; ///< soft-reset the controller when a sender connects (banner)
    int pumpIntervalMs = 2;     ///< longest wait of one pump step, ms (1..100)
    /// Link rate in bytes/s, each direction (0 = unthrottled, as fast as the kernel copies).
    /// A UART at B baud, 8N1, moves B / 10 bytes/s: 11520 for 115200 baud. 0 or 1..100e6.
    double linkBytesPerSecond = 0;
};

class SimServer {
public:
    /// Creates the link and starts the pump thread. Throws TransportError when the pty or
    /// the listener cannot be created (e.g. the TCP port is taken), core::UsageError for
    /// options out of range.
    explicit SimServer(SimServerOptions options = {});
    /// Stops the thread and closes the link.
    ~SimServer();
    SimServer(const SimServer&) = delete;
    SimServer& operator=(const SimServer&) = delete;

    /// "pty /dev/pts/5" or "tcp 127.0.0.1:PORT".
    std::string describe() const;
    /// The spec `fresa send --port` takes: "/dev/pts/5" or "tcp:127.0.0.1:PORT".
    std::string portSpec() const;
    /// The pty slave path ("" for TCP).
    std::string ptyPath() const;
    /// The TCP port listened on (0 for a pty).
    int tcpPort() const;

    /// Stops the pump thread and closes everything; idempotent.
    void stop();
    /// Closes the link now (the pty master or the TCP client), as a pulled cable does.
    /// Returns once the pump thread has done it (at most ~1 s).
    void unplug();
    /// After an unplug: a new pty (new path) or, for TCP, accept the next sender; the
    /// controller restarts (banner) and an injected disconnect fault does not fire again.
    void replug();
    /// True between an unplug (explicit or by the disconnectAfterLines fault) and replug().
    bool unplugged() const;
    /// True while a sender holds the link open.
    bool clientConnected() const;

    /// Every line the controller took from its RX buffer, in order (a copy).
    std::vector<std::string> receivedLines() const;
    /// Bytes the controller dropped because its RX buffer was full.
    std::size_t overflowBytes() const;
    /// Runs `f` on the controller under the server's lock (for inspection in tests).
    void inspect(const std::function<void(const SimGrbl&)>& f) const;
    /// Raises ALARM:code on the controller now (fault injection, SimGrbl::injectAlarm).
    void injectAlarm(int code);

private:
    void openLink();
    void closeLink();
    void pump();
    void pumpPty();
    void pumpTcp();
    void attach();
    void drainController(bool deliver);
    void flushToClient();
    void refillCredit();
    int throttledPollMs(bool wantRead, bool wantWrite) const;
    bool mayRead() const;
    bool mayWrite() const;

    SimServerOptions options_;
    mutable std::mutex mutex_;
    SimGrbl sim_;
    std::thread thread_;
    std::atomic<bool> stop_{false};
    std::atomic<bool> unplugRequest_{false};
    std::atomic<bool> replugRequest_{false};
    std::atomic<bool> unplugged_{false};
    std::atomic<bool> connected_{false};
    std::atomic<int> port_{0};

    int master_ = -1;    ///< pty master
    int listener_ = -1;  ///< tcp listener
    int client_ = -1;    ///< tcp client
    std::string ptyPath_;
    std::string toClient_; ///< controller output not yet written to the link
    // Link-rate throttle (pump thread only): bytes each direction may still move now.
    double rxCredit_ = 0;
    double txCredit_ = 0;
    std::chrono::steady_clock::time_point creditTime_{};
};

} // namespace fresa::machine
