// Fresa — the Machine workspace's link to a GRBL/grblHAL controller: a worker thread that owns the transport and the GrblStreamer, polls it, and reports to the UI thread.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// MachineWorker lives on the UI thread; its engine (a QObject moved to a QThread of its own)
// owns the link (serial/tty, TCP, or an in-process SimServer reached over TCP loopback) and
// the machine::GrblStreamer, and calls GrblStreamer::poll() from a 0 ms QTimer: each poll
// waits at most StreamerParams::readTimeoutMs (10 ms) for input, so commands from the UI
// (queued to the engine's thread) are picked up between polls and the UI never waits for
// the controller. Everything the engine learns comes back as queued calls that emit this
// object's signals on the UI thread (ARCHITECTURE.md rule 5: the worker never touches
// widgets). Connecting (welcome banner, $I) blocks the engine's thread only, for at most ~8 s.
//
// Job control follows issue 6: start, pause (feed hold), resume (cycle start), stop (feed
// hold, then soft reset once held), check mode ($C run of the whole job, every error line
// reported, then $C off and the controller's reset), and on error:N mid-job the streamer
// holds and the UI is asked whether to continue (continueAfterError) or stop (stop(): the
// streamer resets the held controller and the job ends Stopped). One GrblStreamer serves
// a connection: a check run switches it to collect-every-error parameters with
// GrblStreamer::setParams and back. An M0 in the program (a manual tool change) or the
// machine's own hold button holds the controller mid-job: controllerHeld asks the UI, which
// answers with resume() (cycle start) or stop(). Each job can write a machine::JobLog
// (JSON Lines, every line sent and acknowledged) and reports an ETA from the program's
// time estimate (gcode::estimateTime) after the last acknowledged line.
#pragma once

#include "fresa/machine/grbl_streamer.hpp"
#include "fresa/machine/preflight.hpp"
#include "fresa/machine/serial_transport.hpp"
#include "fresa/machine/sim_server.hpp"

#include <QObject>
#include <QString>
#include <QStringList>

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

class QThread;

namespace fresa::app {

/// Where to connect.
struct MachineLink {
    enum class Kind {
        Port,      ///< a serial device or tty/pty path (machine::openTransport picks the transport)
        Tcp,       ///< a networked controller at host:port
        Simulator, ///< a machine::SimServer started in this process, reached over 127.0.0.1
    };
    Kind kind = Kind::Simulator;
    std::string port;                 ///< Port: "/dev/ttyUSB0", "/dev/pts/5", ...
    int baud = machine::kDefaultBaud; ///< Port: bits/s (ignored by ptys)
    std::string host = "127.0.0.1";   ///< Tcp
    int tcpPort = 0;                  ///< Tcp: 1..65535
    /// Simulator: the controller's setup (its link is always TCP on an ephemeral loopback
    /// port). The default is builtInSimulator().
    machine::SimServerOptions simulator;

    /// "the built-in simulator", "/dev/ttyUSB0 at 115200 baud", "tcp 10.0.0.5:23".
    std::string describe() const;
};

/// The built-in simulated controller: grblHAL, 4 axes XYZA, 1024-byte RX buffer, 35 planner
/// blocks, 256-byte lines, motion in real time (speedup 1).
machine::SimServerOptions builtInSimulator();

/// What the UI shows about the controller, sent on every status report and state change.
struct MachineSnapshot {
    machine::MachineStatus status;                          ///< positions in mm (X Y Z) and degrees (A)
    machine::StreamState stream = machine::StreamState::Idle; ///< the streamer's job state
    bool busy = false;       ///< a job, a check run or its $C switching is in progress
    bool checking = false;   ///< the job streaming now is a $C check run
    std::string axisLetters; ///< "XYZA" (from $I, else "XYZA")
};

/// Counters of the job streaming now.
struct MachineJobProgress {
    std::size_t total = 0;            ///< job lines (after cleaning)
    std::size_t sent = 0;             ///< written to the link
    std::size_t acknowledged = 0;     ///< answered by ok or error:N
    std::int64_t lastAcknowledgedSourceLine = 0; ///< 1-based line in the file, 0 = none yet
    double elapsedSeconds = 0.0;
    /// Remaining time, s. With MachineJob::secondsAfterLine: the larger of the estimate for
    /// the lines after the last acknowledged one and the job's estimate minus the time it
    /// has been moving (the controller acknowledges lines as they enter its planner, before
    /// they are cut); motion at the profile's limits and 100 % overrides, holds not
    /// counted; 0 once Finished. Without: from the line rate so far. < 0 = not known yet.
    double etaSeconds = -1.0;
    bool etaEstimated = false;        ///< etaSeconds comes from the time estimate
    std::size_t bufferedBytes = 0;    ///< unacknowledged bytes in the controller's RX buffer
    int rxBufferSize = 0;             ///< bytes
    bool checking = false;
};

/// An error:N reply to a job line.
struct MachineJobError {
    int code = 0;
    std::int64_t sourceLine = 0; ///< 1-based line in the file
    std::string text;            ///< the cleaned line
    std::string message;         ///< machine::describeError(code, firmware)
};

/// One program to stream (MachineWorker::startJob).
struct MachineJob {
    QString name;                          ///< shown and used in messages ("setup-1.nc")
    std::vector<machine::StreamLine> lines; ///< machine::prepareProgram or machine::planResume output
    /// Optional: [source line L] = estimated seconds of the program after line L (index 0 =
    /// the whole program), for the ETA. Lines past the end count as 0 s.
    std::vector<double> secondsAfterLine;
    /// Optional: a machine::JobLog is appended here ("" = none). A log that cannot be opened
    /// or written is reported on the console and dropped; the job goes on.
    std::string logPath;
    bool checkFirst = false; ///< a $C run of the whole job first; the real run only when no line was rejected
    bool checkOnly = false;  ///< the $C run alone
};


/// Real-time override kinds.
enum class Override { Feed, Rapid, Spindle };

/// The real-time bytes that set override `kind` to `percent`, independent of the current
/// value: the reset byte (100 %), then +-10 % and +-1 % steps (GRBL 1.1's only steps).
/// Feed and spindle are clamped to GRBL's 10..200 %; rapid has only 100, 50 and 25 %, the
/// nearest one is taken (>= 75 -> 100, >= 37.5 -> 50, else 25): one byte.
std::vector<machine::Realtime> overrideCommands(Override kind, int percent);

/// The `$J=` line that jogs `axis` (0..3 = X Y Z A) by `distance` (mm, or degrees for A)
/// in incremental millimetre mode at `feed` (mm/min, deg/min for a pure A jog, > 0).
/// Throws core::UsageError for an axis outside 0..3, a zero or non-finite distance, or a
/// feed <= 0.
std::string jogCommand(int axis, double distance, double feed);

class MachineEngine;

class MachineWorker final : public QObject {
    Q_OBJECT
public:
    explicit MachineWorker(QObject* parent = nullptr);
    /// Disconnects (a running job is left to the controller: nothing more is sent), stops
    /// the built-in simulator and joins the thread.
    ~MachineWorker() override;

    // Every command returns at once; the engine runs it on its thread in call order.
    /// Drops any current link, then connects: banner (a soft reset when none comes in
    /// 2.5 s), then $I. Emits connected or connectFailed.
    void connectTo(const MachineLink& link);
    /// Closes the link (and stops the built-in simulator). Emits disconnected (byUser).
    void disconnectLink();
    /// Streams `job`. `checkFirst`: a $C run of the whole job first; the real run starts only
    /// when no line was rejected (checkFinished reports the errors either way). `checkOnly`:
    /// the $C run alone.
    void startJob(MachineJob job);
    /// The same with only lines and flags (no ETA estimate, no job log).
    void startJob(const QString& name, std::vector<machine::StreamLine> lines, bool checkFirst = false,
                  bool checkOnly = false);
    void pause();
    /// Cycle start: after pause(), or after controllerHeld (an M0 pause, the machine's hold).
    void resume();
    /// Ends the job (feed hold, soft reset once held); also after an error prompt or a
    /// controller hold. The job ends Stopped.
    void stop();
    /// After errorPrompt: go on with the next line (cycle start after the hold).
    void continueAfterError();
    void setOverride(Override kind, int percent);
    void sendRealtime(machine::Realtime command);
    /// A step jog, see jogCommand.
    void jog(int axis, double distance, double feed);
    /// A continuous jog: a jog of one minute at `feed` in direction `sign` (+1/-1), to be
    /// ended with jogCancel() (the key or button released).
    void jogContinuous(int axis, int sign, double feed);
    void jogCancel();
    void home();   ///< $H
    void unlock(); ///< $X
    /// G10 L20 P0 <axis>0: the work coordinate of `axis` (0..3) becomes 0 here.
    void zeroAxis(int axis);
    /// G10 L20 P0 X0 Y0 Z0 A0.
    void zeroAll();
    /// Any send-response command or G-code block typed by the user.
    void sendCommand(const QString& line);
    /// Whether '?' queries and status reports appear in consoleLines (default off: 5 per second).
    void setConsoleShowsStatus(bool show);

    bool isConnected() const { return connected_; }
    /// GrblStreamers made so far (one per successful or attempted connection), for
    /// diagnostics and tests: check runs reuse the connection's streamer.
    int streamersCreated() const;

Q_SIGNALS:
    /// `description`: the link; `controller`: firmware, version, RX buffer, axes.
    void connected(const QString& description, const QString& controller);
    /// Right after connected: what the controller told for machine::preflight (axes from
    /// $I, soft limits and max travel from $$; the work offset comes with the status reports).
    void controllerFacts(const fresa::machine::ControllerFacts& facts);
    void connectFailed(const QString& message);
    /// The link is gone. `byUser` false: it failed (`message` names the fault and the last
    /// acknowledged line, `lastAcknowledgedSourceLine`, 0 = none, of job `jobName`).
    void disconnected(const QString& message, qint64 lastAcknowledgedSourceLine, const QString& jobName, bool byUser);
    void statusChanged(const fresa::app::MachineSnapshot& snapshot);
    void jobStarted(const QString& name, qulonglong lines, bool checking);
    /// At most ~10 per second while a job streams, and once when it ends.
    void jobProgress(const fresa::app::MachineJobProgress& progress);
    /// An error:N stopped the job (feed hold sent): answer with continueAfterError() or stop().
    void errorPrompt(const fresa::app::MachineJobError& error);
    /// The controller holds mid-job without pause(): `sourceLine` is the M0/M1 line it
    /// reached (0 = no program pause was sent: the machine's hold button or door). Once per
    /// hold; answer with resume() or stop().
    void controllerHeld(qint64 sourceLine);
    /// The controller raised ALARM:code (code 0: it reports Alarm state without a code);
    /// `text` is machine::describeAlarm: what happened and what to do.
    void alarmRaised(int code, const QString& text);
    /// The $C run ended; `errors`: one "line N 'TEXT': error:.." entry per rejected line.
    void checkFinished(const QStringList& errors, bool complete);
    /// The job left the streamer: Finished, Stopped, Error (not resumable, or stop after an
    /// error prompt), Alarm. `message` says why when not Finished.
    void jobEnded(fresa::machine::StreamState state, const QString& message);
    /// A job could not start (a line too long for the RX buffer, ...).
    void jobFailed(const QString& message);
    /// A jog, home, unlock, zero or typed command was refused: the reason.
    void commandFailed(const QString& message);
    /// Raw traffic, "> " sent, "< " received, "# " notes; batched (at most 400 per batch,
    /// the rest summarised).
    void consoleLines(const QStringList& lines);

private:
    friend class MachineEngine;
    template <typename F> void post(F&& f);

    std::shared_ptr<std::atomic<int>> streamers_;
    QThread* thread_;
    MachineEngine* engine_;
    bool connected_ = false;
};

} // namespace fresa::app
