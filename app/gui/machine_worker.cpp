// SPDX-License-Identifier: GPL-3.0-or-later
// MachineWorker: the controller link on its own thread (see machine_worker.hpp).
#include "gui/machine_worker.hpp"

#include "fresa/core/error.hpp"
#include "fresa/machine/grbl_codes.hpp"
#include "fresa/machine/job_log.hpp"
#include "fresa/machine/pty_transport.hpp"
#include "fresa/machine/tcp_transport.hpp"

#include <QMetaObject>
#include <QPointer>
#include <QThread>
#include <QTimer>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <memory>
#include <optional>

namespace fresa::app {

namespace m = fresa::machine;
using namespace std::chrono_literals;
using Clock = std::chrono::steady_clock;

namespace {

constexpr const char* kAxisLetters = "XYZA";
constexpr int kMaxConsoleBatch = 400;
constexpr auto kProgressPeriod = 100ms;
constexpr auto kConsolePeriod = 50ms;

QString qs(const std::string& s) { return QString::fromStdString(s); }

std::string number(double v)
{
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.3f", v);
    return buf;
}

/// A readable name of a real-time byte for the console.
std::string realtimeName(int code)
{
    switch (static_cast<m::Realtime>(code)) {
    case m::Realtime::StatusQuery: return "? (status)";
    case m::Realtime::CycleStart: return "~ (cycle start)";
    case m::Realtime::FeedHold: return "! (feed hold)";
    case m::Realtime::SoftReset: return "0x18 (soft reset)";
    case m::Realtime::SafetyDoor: return "0x84 (safety door)";
    case m::Realtime::JogCancel: return "0x85 (jog cancel)";
    case m::Realtime::FeedOverrideReset: return "0x90 (feed 100%)";
    case m::Realtime::FeedOverridePlus10: return "0x91 (feed +10%)";
    case m::Realtime::FeedOverrideMinus10: return "0x92 (feed -10%)";
    case m::Realtime::FeedOverridePlus1: return "0x93 (feed +1%)";
    case m::Realtime::FeedOverrideMinus1: return "0x94 (feed -1%)";
    case m::Realtime::RapidOverride100: return "0x95 (rapid 100%)";
    case m::Realtime::RapidOverride50: return "0x96 (rapid 50%)";
    case m::Realtime::RapidOverride25: return "0x97 (rapid 25%)";
    case m::Realtime::SpindleOverrideReset: return "0x99 (spindle 100%)";
    case m::Realtime::SpindleOverridePlus10: return "0x9A (spindle +10%)";
    case m::Realtime::SpindleOverrideMinus10: return "0x9B (spindle -10%)";
    case m::Realtime::SpindleOverridePlus1: return "0x9C (spindle +1%)";
    case m::Realtime::SpindleOverrideMinus1: return "0x9D (spindle -1%)";
    case m::Realtime::SpindleStopToggle: return "0x9E (spindle stop)";
    case m::Realtime::FloodToggle: return "0xA0 (flood)";
    case m::Realtime::MistToggle: return "0xA1 (mist)";
    }
    char buf[16];
    std::snprintf(buf, sizeof buf, "0x%02X", code);
    return buf;
}

void checkAxis(int axis)
{
    if (axis < 0 || axis > 3)
        throw core::UsageError("machine axis must be 0..3 (X Y Z A), got " + std::to_string(axis));
}

} // namespace

std::string MachineLink::describe() const
{
    switch (kind) {
    case Kind::Port: return port + " at " + std::to_string(baud) + " baud";
    case Kind::Tcp: return "tcp " + host + ":" + std::to_string(tcpPort);
    case Kind::Simulator: break;
    }
    return "the built-in simulator";
}

m::SimServerOptions builtInSimulator()
{
    m::SimServerOptions o;
    o.link = m::SimServerOptions::Link::Tcp;
    o.tcpPort = 0;
    o.controller.grblHal = true;
    o.controller.rxBufferSize = 1024;
    o.controller.plannerBlocks = 35;
    o.controller.maxLineLength = 256;
    o.controller.axes = "XYZA";
    return o;
}


std::vector<m::Realtime> overrideCommands(Override kind, int percent)
{
    using R = m::Realtime;
    if (kind == Override::Rapid) {
        if (percent >= 75) return {R::RapidOverride100};
        if (2 * percent >= 75) return {R::RapidOverride50};
        return {R::RapidOverride25};
    }
    const bool feed = kind == Override::Feed;
    std::vector<R> out{feed ? R::FeedOverrideReset : R::SpindleOverrideReset};
    int d = std::clamp(percent, 10, 200) - 100;
    for (; d >= 10; d -= 10) out.push_back(feed ? R::FeedOverridePlus10 : R::SpindleOverridePlus10);
    for (; d <= -10; d += 10) out.push_back(feed ? R::FeedOverrideMinus10 : R::SpindleOverrideMinus10);
    for (; d > 0; --d) out.push_back(feed ? R::FeedOverridePlus1 : R::SpindleOverridePlus1);
    for (; d < 0; ++d) out.push_back(feed ? R::FeedOverrideMinus1 : R::SpindleOverrideMinus1);
    return out;
}

std::string jogCommand(int axis, double distance, double feed)
{
    checkAxis(axis);
    if (!std::isfinite(distance) || distance == 0.0)
        throw core::UsageError("jog distance must be finite and not 0, got " + number(distance));
    if (!std::isfinite(feed) || feed <= 0.0) throw core::UsageError("jog feed must be > 0 mm/min, got " + number(feed));
    return std::string("$J=G91G21") + kAxisLetters[axis] + number(distance) + "F" + number(feed);
}

// ------------------------------------------------------------------------------------------
// The engine: every member runs on the worker thread.

class MachineEngine final : public QObject {
public:

    explicit MachineEngine(MachineWorker* owner, std::shared_ptr<std::atomic<int>> streamers)
        : owner_(owner), streamers_(std::move(streamers))
    {
    }

    void connectTo(const MachineLink& link);
    void disconnectLink(bool byUser);
    void startJob(MachineJob job);
    void pause() { guard([&] { if (streamer_) streamer_->pause(); }); }
    void resume() { guard([&] { if (streamer_) streamer_->resume(); }); }
    void stop();
    void continueAfterError();
    void realtime(m::Realtime c) { guard([&] { if (streamer_) streamer_->sendRealtime(c); }); }
    void command(const std::string& line, const std::string& what);
    void setConsoleShowsStatus(bool show) { showStatus_ = show; }
    void shutdown() { disconnectLink(true); }

private:
    enum class Phase { None, CheckEntering, Checking, CheckLeaving, Streaming };

    std::unique_ptr<m::GrblStreamer> makeStreamer();
    /// Switches the one streamer between job and $C check parameters (no job active).
    void applyParams(bool check);
    void openLog(const std::string& path);
    void beginLog(std::size_t lines);
    void endLog(m::StreamState state);
    void watchHold();
    void step();
    void afterPoll(bool force);
    void onStateChange(m::StreamState from, m::StreamState to);
    void finishCheck();
    void startStreaming(bool check);
    void lostLink(const std::string& message, std::int64_t lastAck);
    void log(const m::LogEvent& e);
    void note(const std::string& text) { console_.push_back(qs("# " + text)); }
    void flushConsole(bool force);
    void postSnapshot();
    void postProgress();
    template <typename F> void guard(F&& f);
    template <typename F> void post(F&& f) { owner_->post(std::forward<F>(f)); }

    MachineWorker* owner_; ///< only for post(): never dereferenced here otherwise
    std::shared_ptr<std::atomic<int>> streamers_;
    QTimer* timer_ = nullptr;
    Clock::time_point streamerMade_{};
    std::unique_ptr<m::SimServer> sim_;
    std::unique_ptr<m::Transport> link_;
    std::unique_ptr<m::GrblStreamer> streamer_;
    m::ControllerInfo info_;
    m::ControllerFacts facts_;
    int rxBuffer_ = 128;
    std::string axes_ = kAxisLetters;
    bool showStatus_ = false;
    bool announced_ = false; ///< connected was posted: snapshots may follow (never before it)

    // The job.
    Phase phase_ = Phase::None;
    QString jobName_;
    std::vector<m::StreamLine> lines_;
    bool checkFirst_ = false;
    bool checkOnly_ = false;
    int welcomesBeforeLeave_ = 0;
    bool leaveReplied_ = false;
    Clock::time_point leaveTime_{};
    Clock::time_point jobStart_{};
    Clock::time_point lastProgress_{};
    m::StreamState lastState_ = m::StreamState::Idle;
    std::size_t errorsSeen_ = 0; ///< job errors already prompted for
    std::optional<m::CommandResult> enterResult_; ///< the reply to "$C" entering check mode
    std::vector<double> secondsAfterLine_;
    bool estimating_ = false;        ///< the job streaming now has a time estimate
    double motionSeconds_ = 0.0;     ///< time the job ran without a hold, s
    Clock::time_point lastTick_{};
    std::unique_ptr<m::JobLog> jobLog_;
    bool logBegun_ = false;
    bool holdReported_ = false;      ///< controllerHeld sent for the current hold
    std::size_t pauseSearchFrom_ = 0; ///< job index after the last M0 reported

    QStringList console_;
    std::size_t consoleDropped_ = 0;
    Clock::time_point lastConsole_{};
};

template <typename F> void MachineWorker::post(F&& f)
{
    QMetaObject::invokeMethod(this, std::forward<F>(f), Qt::QueuedConnection);
}

template <typename F> void MachineEngine::guard(F&& f)
{
    try {
        f();
    } catch (const m::DisconnectedError& e) {
        lostLink(e.what(), e.lastAcknowledgedSourceLine());
    } catch (const m::TransportError& e) {
        lostLink(e.what(), streamer_ ? streamer_->stats().lastAcknowledgedSourceLine : 0);
    } catch (const core::Error& e) {
        const QString message = qs(e.what());
        post([o = owner_, message] { Q_EMIT o->commandFailed(message); });
    }
    afterPoll(true);
}

namespace {

m::StreamerParams streamerParams(bool check)
{
    m::StreamerParams p;
    p.readTimeoutMs = 10;
    p.linkTimeoutMs = 10000; // no byte for 10 s while a reply is due: the link is dead
    if (check) {
        // As `fresa send --check`: collect every error; $C answers without moving and the
        // machine reports Check, never Idle.
        p.stopOnError = false;
        p.holdOnError = false;
        p.waitForIdle = false;
    }
    return p;
}

} // namespace

std::unique_ptr<m::GrblStreamer> MachineEngine::makeStreamer()
{
    m::StreamerParams p = streamerParams(false);
    p.rxBufferSize = 128; // until $I tells
    auto s = std::make_unique<m::GrblStreamer>(*link_, p);
    streamerMade_ = Clock::now();
    streamers_->fetch_add(1);
    s->setLogCallback([this](const m::LogEvent& e) { log(e); });
    s->setStatusCallback([this](const m::MachineStatus&) { postSnapshot(); });
    return s;
}

void MachineEngine::applyParams(bool check)
{
    if (!streamer_) return;
    // setParams keeps the RX buffer size in use ($I's, or a smaller true size learnt from
    // an idle status report: grblHAL's ring buffer keeps one byte free).
    streamer_->setParams(streamerParams(check));
}

void MachineEngine::openLog(const std::string& path)
{
    jobLog_.reset();
    logBegun_ = false;
    if (path.empty()) return;
    try {
        m::JobLogOptions o;
        o.firmware = info_.firmware;
        o.syncEvery = 64;
        jobLog_ = std::make_unique<m::JobLog>(path, o);
        note("job log: " + path);
    } catch (const core::Error& e) {
        note(std::string("no job log: ") + e.what());
    }
}

void MachineEngine::beginLog(std::size_t lines)
{
    if (!jobLog_ || !link_) return;
    try {
        jobLog_->begin(jobName_.toStdString(), lines, link_->describe());
        logBegun_ = true;
    } catch (const core::Error& e) {
        note(std::string("job log dropped: ") + e.what());
        jobLog_.reset();
    }
}

void MachineEngine::endLog(m::StreamState state)
{
    if (!jobLog_ || !logBegun_ || !streamer_) return;
    logBegun_ = false;
    try {
        jobLog_->end(state, streamer_->stats(), Clock::now() - streamerMade_);
    } catch (const core::Error& e) {
        note(std::string("job log dropped: ") + e.what());
        jobLog_.reset();
    }
}

void MachineEngine::watchHold()
{
    if (!streamer_ || phase_ != Phase::Streaming) return;
    if (!streamer_->heldByController()) {
        holdReported_ = false;
        return;
    }
    if (holdReported_) return;
    holdReported_ = true;
    // The program pause the controller reached: the first M0/M1 sent after the last one
    // reported (holds come in program order); none: the machine's own hold.
    std::int64_t line = 0;
    const std::size_t sent = std::min(streamer_->stats().sent, lines_.size());
    for (std::size_t i = pauseSearchFrom_; i < sent; ++i)
        if (m::isProgramPause(lines_[i].text)) {
            line = lines_[i].sourceLine;
            pauseSearchFrom_ = i + 1;
            break;
        }
    note(line > 0 ? "program pause (M0) at line " + std::to_string(line) + ": waiting for the operator"
                  : std::string("the controller holds (its hold button or door?): waiting for the operator"));
    post([o = owner_, line] { Q_EMIT o->controllerHeld(line); });
}

void MachineEngine::connectTo(const MachineLink& link)
{
    disconnectLink(true);
    announced_ = false;
    try {
        if (link.kind == MachineLink::Kind::Simulator) {
            m::SimServerOptions o = link.simulator;
            o.link = m::SimServerOptions::Link::Tcp;
            o.tcpPort = 0;
            sim_ = std::make_unique<m::SimServer>(o);
            link_ = std::make_unique<m::TcpTransport>("127.0.0.1", sim_->tcpPort());
        } else if (link.kind == MachineLink::Kind::Tcp) {
            link_ = std::make_unique<m::TcpTransport>(link.host, link.tcpPort);
        } else {
            if (link.port.empty()) throw core::UsageError("no port chosen");
            link_ = m::openTransport(link.port, link.baud);
        }
        rxBuffer_ = 128;
        streamer_ = makeStreamer();
        // The banner (a board that resets on open prints it), else ask for one.
        if (!streamer_->awaitWelcome(2500ms)) {
            streamer_->sendRealtime(m::Realtime::SoftReset);
            if (!streamer_->awaitWelcome(2500ms))
                throw core::Error("no GRBL/grblHAL welcome from " + link_->describe() +
                                  " within 5 s (wrong port or baud rate? is the controller powered?)");
        }
        info_ = streamer_->identify(5s);
        rxBuffer_ = streamer_->rxBufferSize();
        axes_ = info_.axisLetters.empty() ? std::string(kAxisLetters) : info_.axisLetters;
        facts_ = m::ControllerFacts{};
        facts_.axisLetters = info_.axisLetters;
        // Soft limits ($20) and max travel ($130..$132) for the preflight check.
        try {
            const m::CommandResult r = streamer_->runCommand("$$", 5s);
            if (r.ok) m::readTravelSettings(r.responses, facts_);
        } catch (const m::DisconnectedError&) {
            throw;
        } catch (const core::Error& e) {
            note(std::string("no settings from $$: ") + e.what());
        }
    } catch (const core::Error& e) {
        std::string message = link.describe() + ": " + e.what();
        streamer_.reset();
        link_.reset();
        sim_.reset();
        flushConsole(true);
        post([o = owner_, message = qs(message)] { Q_EMIT o->connectFailed(message); });
        return;
    }
    const std::string controller = std::string(info_.firmware == m::Firmware::GrblHal ? "grblHAL " : "GRBL ") +
                                   info_.version + ", " + std::to_string(rxBuffer_) + "-byte RX buffer, axes " + axes_;
    note("connected to " + link_->describe() + ": " + controller);
    lastState_ = streamer_->state();
    if (timer_ == nullptr) {
        timer_ = new QTimer(this);
        timer_->setInterval(0);
        connect(timer_, &QTimer::timeout, this, [this] { step(); });
    }
    timer_->start();
    post([o = owner_, d = qs(link.kind == MachineLink::Kind::Simulator ? "built-in simulator (" + link_->describe() + ")"
                                                                      : link_->describe()),
          c = qs(controller), f = facts_] {
        o->connected_ = true;
        Q_EMIT o->connected(d, c);
        Q_EMIT o->controllerFacts(f);
    });
    announced_ = true;
    postSnapshot();
    flushConsole(true);
}

void MachineEngine::disconnectLink(bool byUser)
{
    if (timer_ != nullptr) timer_->stop();
    announced_ = false;
    const bool had = link_ != nullptr;
    const QString job = jobName_;
    if (phase_ != Phase::None) endLog(m::StreamState::Disconnected);
    jobLog_.reset();
    streamer_.reset();
    link_.reset();
    sim_.reset();
    phase_ = Phase::None;
    lines_.clear();
    if (had && byUser) {
        note("disconnected");
        flushConsole(true);
        post([o = owner_, job] {
            o->connected_ = false;
            Q_EMIT o->disconnected(QObject::tr("Disconnected."), 0, job, true);
        });
    }
}

void MachineEngine::lostLink(const std::string& message, std::int64_t lastAck)
{
    const QString job = phase_ != Phase::None ? jobName_ : QString();
    announced_ = false;
    note("link lost: " + message);
    if (phase_ != Phase::None) endLog(m::StreamState::Disconnected);
    jobLog_.reset();
    flushConsole(true);
    if (timer_ != nullptr) timer_->stop();
    streamer_.reset();
    link_.reset();
    // The simulator stays up when only its link dropped (an injected fault); a reconnect
    // makes a fresh one.
    phase_ = Phase::None;
    post([o = owner_, msg = qs(message), lastAck, job] {
        o->connected_ = false;
        Q_EMIT o->disconnected(msg, lastAck, job, false);
    });
}

void MachineEngine::startJob(MachineJob job)
{
    const QString name = job.name;
    std::vector<m::StreamLine>& lines = job.lines;
    if (!streamer_) {
        post([o = owner_] { Q_EMIT o->jobFailed(QObject::tr("Not connected to a controller.")); });
        return;
    }
    if (phase_ != Phase::None) {
        post([o = owner_] { Q_EMIT o->jobFailed(QObject::tr("A job is already running.")); });
        return;
    }
    if (lines.empty()) {
        post([o = owner_, name] { Q_EMIT o->jobFailed(QObject::tr("%1 has no G-code lines to send.").arg(name)); });
        return;
    }
    // Refuse a line that cannot fit the RX buffer before anything is sent (startJob would
    // throw too, but only when the real run starts, after a check run).
    for (const m::StreamLine& l : lines)
        if (l.text.size() + 1 > static_cast<std::size_t>(rxBuffer_)) {
            const QString message = QObject::tr("%1, line %2: %3 bytes with its newline, more than the controller's "
                                                "%4-byte RX buffer")
                                        .arg(name)
                                        .arg(l.sourceLine)
                                        .arg(l.text.size() + 1)
                                        .arg(rxBuffer_);
            post([o = owner_, message] { Q_EMIT o->jobFailed(message); });
            return;
        }
    jobName_ = name;
    lines_ = std::move(lines);
    secondsAfterLine_ = std::move(job.secondsAfterLine);
    checkFirst_ = job.checkFirst || job.checkOnly;
    checkOnly_ = job.checkOnly;
    openLog(job.logPath);
    if (checkFirst_) {
        guard([&] {
            applyParams(true);
            phase_ = Phase::CheckEntering;
            note("check mode: $C");
            enterResult_.reset();
            // The reply is handled in afterPoll(), outside poll(): a callback must not
            // replace the streamer that is calling it.
            streamer_->queueCommand("$C", [this](const m::CommandResult& r) { enterResult_ = r; });
        });
        return;
    }
    startStreaming(false);
}

void MachineEngine::startStreaming(bool check)
{
    try {
        streamer_->startJob(lines_);
    } catch (const m::DisconnectedError& e) {
        lostLink(e.what(), e.lastAcknowledgedSourceLine());
        return;
    } catch (const core::Error& e) {
        phase_ = Phase::None;
        const QString message = jobName_ + ": " + qs(e.what());
        post([o = owner_, message] { Q_EMIT o->jobFailed(message); });
        return;
    }
    phase_ = check ? Phase::Checking : Phase::Streaming;
    lastState_ = streamer_->state();
    jobStart_ = Clock::now();
    lastProgress_ = {};
    errorsSeen_ = 0;
    holdReported_ = false;
    pauseSearchFrom_ = 0;
    estimating_ = !check && !secondsAfterLine_.empty();
    motionSeconds_ = 0.0;
    lastTick_ = jobStart_;
    beginLog(lines_.size());
    post([o = owner_, n = jobName_, count = static_cast<qulonglong>(lines_.size()), check] {
        Q_EMIT o->jobStarted(n, count, check);
    });
    postSnapshot();
}

void MachineEngine::stop()
{
    guard([&] {
        if (!streamer_) return;
        const m::StreamState s = streamer_->state();
        if (phase_ == Phase::CheckEntering) return; // the $C reply comes at once; stop the check run then
        if (s == m::StreamState::Error && !(phase_ == Phase::Streaming && streamer_->errorResumable())) return;
        // Running, Paused, held by the controller (M0), or held after an error:N reply: feed
        // hold, then a soft reset once held; the controller keeps its position and forgets
        // the buffered lines. The job ends Stopped.
        streamer_->stop();
    });
}

void MachineEngine::continueAfterError()
{
    guard([&] {
        if (!streamer_ || phase_ != Phase::Streaming) return;
        streamer_->resumeAfterError();
    });
}

void MachineEngine::command(const std::string& line, const std::string& what)
{
    guard([&] {
        if (!streamer_) throw core::UsageError("not connected to a controller");
        if (phase_ != Phase::None) throw core::UsageError(what + " is not possible while a job runs");
        streamer_->queueCommand(line, [this, what, fw = info_.firmware](const m::CommandResult& r) {
            if (r.ok) return;
            const QString message = qs(what + " (" + r.command + ") refused: " +
                                       (r.errorCode != 0 ? m::describeError(r.errorCode, fw)
                                                         : std::string("the controller reset")));
            post([o = owner_, message] { Q_EMIT o->commandFailed(message); });
        });
    });
}

void MachineEngine::step()
{
    if (!streamer_) return;
    try {
        streamer_->poll();
    } catch (const m::DisconnectedError& e) {
        lostLink(e.what(), e.lastAcknowledgedSourceLine());
        return;
    } catch (const core::Error& e) {
        lostLink(e.what(), streamer_ ? streamer_->stats().lastAcknowledgedSourceLine : 0);
        return;
    }
    afterPoll(false);
}

void MachineEngine::afterPoll(bool force)
{
    if (!streamer_) {
        flushConsole(true);
        return;
    }
    const m::StreamState s = streamer_->state();
    if (s != lastState_) {
        const m::StreamState from = lastState_;
        lastState_ = s;
        onStateChange(from, s);
        if (!streamer_) return;
    }
    if (phase_ == Phase::CheckEntering && enterResult_) {
        const m::CommandResult r = *enterResult_;
        enterResult_.reset();
        if (r.ok) {
            startStreaming(true);
        } else {
            const QString message = QObject::tr("The controller refused check mode ($C): %1")
                                        .arg(r.errorCode != 0 ? qs(m::describeError(r.errorCode, info_.firmware))
                                                              : QObject::tr("it reset"));
            phase_ = Phase::None;
            applyParams(false);
            jobLog_.reset();
            post([o = owner_, message] { Q_EMIT o->jobFailed(message); });
        }
        if (!streamer_) return;
    }
    if (phase_ == Phase::CheckLeaving) {
        // $C off soft-resets the controller: wait for its banner (3 s at most) before the
        // next job, or the banner would arrive mid-job and end it.
        const bool banner = streamer_->welcomeCount() > welcomesBeforeLeave_;
        if (leaveReplied_ && (banner || Clock::now() - leaveTime_ > 3s)) finishCheck();
    }
    watchHold();
    const auto now = Clock::now();
    if (phase_ == Phase::Streaming) {
        // Motion time: the job Running and the machine not held.
        const m::MachineState ms = streamer_->machineStatus().state;
        if (streamer_->state() == m::StreamState::Running && ms != m::MachineState::Hold &&
            ms != m::MachineState::Door && ms != m::MachineState::Alarm)
            motionSeconds_ += std::chrono::duration<double>(now - lastTick_).count();
        lastTick_ = now;
    }
    if ((phase_ == Phase::Streaming || phase_ == Phase::Checking) && (force || now - lastProgress_ >= kProgressPeriod)) {
        lastProgress_ = now;
        postProgress();
    }
    flushConsole(force);
}

void MachineEngine::onStateChange(m::StreamState, m::StreamState to)
{
    postSnapshot();
    const m::JobStats& st = streamer_->stats();
    if (phase_ == Phase::Checking) {
        if (to == m::StreamState::Running) return;
        postProgress();
        if (to == m::StreamState::Finished || to == m::StreamState::Error || to == m::StreamState::Alarm ||
            to == m::StreamState::Stopped) {
            QStringList errors;
            for (const m::JobError& e : st.errors)
                errors << QObject::tr("line %1 '%2': %3").arg(e.sourceLine).arg(qs(e.text), qs(e.message));
            const bool complete = to == m::StreamState::Finished;
            if (!complete) checkOnly_ = true; // an interrupted check never leads to cutting
            if (to == m::StreamState::Alarm) {
                const int code = st.alarmCode.value_or(0);
                const QString text = code != 0 ? qs(m::describeAlarm(code, info_.firmware)) : qs(st.message);
                post([o = owner_, code, text] { Q_EMIT o->alarmRaised(code, text); });
            }
            if (!errors.isEmpty()) checkOnly_ = true;
            post([o = owner_, errors, complete] { Q_EMIT o->checkFinished(errors, complete); });
            if (to == m::StreamState::Stopped || to == m::StreamState::Alarm) {
                // The reset already left check mode (GRBL clears it on reset).
                endLog(to);
                jobLog_.reset();
                phase_ = Phase::None;
                applyParams(false);
                postSnapshot(); // busy = false before the end is reported
                post([o = owner_, to, msg = qs(st.message)] { Q_EMIT o->jobEnded(to, msg); });
                return;
            }
            endLog(to);
            phase_ = Phase::CheckLeaving;
            welcomesBeforeLeave_ = streamer_->welcomeCount();
            leaveReplied_ = false;
            note("check mode off: $C");
            streamer_->queueCommand("$C", [this](const m::CommandResult&) {
                leaveReplied_ = true;
                leaveTime_ = Clock::now();
            });
        }
        return;
    }
    if (phase_ != Phase::Streaming) return;
    switch (to) {
    case m::StreamState::Error:
        if (st.errors.size() > errorsSeen_) {
            // error:N with stopOnError: the streamer held the machine, the user decides.
            errorsSeen_ = st.errors.size();
            const m::JobError& e = st.errors.back();
            MachineJobError err{e.code, e.sourceLine, e.text, m::describeError(e.code, info_.firmware)};
            postProgress();
            post([o = owner_, err] { Q_EMIT o->errorPrompt(err); });
        } else {
            endLog(to);
            jobLog_.reset();
            phase_ = Phase::None;
            postProgress();
            postSnapshot(); // busy = false before the end is reported
            post([o = owner_, msg = qs(st.message)] { Q_EMIT o->jobEnded(m::StreamState::Error, msg); });
        }
        break;
    case m::StreamState::Alarm: {
        endLog(to);
        jobLog_.reset();
        phase_ = Phase::None;
        postProgress();
        const int code = st.alarmCode.value_or(0);
        const QString text = code != 0 ? qs(m::describeAlarm(code, info_.firmware)) : qs(st.message);
        post([o = owner_, code, text] { Q_EMIT o->alarmRaised(code, text); });
        postSnapshot(); // busy = false before the end is reported
        post([o = owner_, msg = qs(st.message)] { Q_EMIT o->jobEnded(m::StreamState::Alarm, msg); });
        break;
    }
    case m::StreamState::Finished:
    case m::StreamState::Stopped:
        endLog(to);
        jobLog_.reset();
        phase_ = Phase::None;
        postProgress();
        postSnapshot(); // busy = false before the end is reported
        post([o = owner_, to, msg = qs(st.message)] { Q_EMIT o->jobEnded(to, msg); });
        break;
    default: break;
    }
}

void MachineEngine::finishCheck()
{
    const bool run = checkFirst_ && !checkOnly_;
    applyParams(false);
    lastState_ = streamer_->state();
    phase_ = Phase::None;
    if (!run) jobLog_.reset();
    if (run) {
        note("check passed: streaming " + jobName_.toStdString());
        startStreaming(false);
    } else {
        postSnapshot();
        post([o = owner_, n = jobName_] {
            Q_EMIT o->jobEnded(m::StreamState::Finished, QObject::tr("check of %1 done").arg(n));
        });
    }
}

void MachineEngine::postSnapshot()
{
    if (!streamer_ || !announced_) return;
    MachineSnapshot snap;
    snap.status = streamer_->machineStatus();
    snap.stream = streamer_->state();
    snap.busy = phase_ != Phase::None;
    snap.checking = phase_ == Phase::CheckEntering || phase_ == Phase::Checking || phase_ == Phase::CheckLeaving;
    snap.axisLetters = axes_;
    post([o = owner_, snap] { Q_EMIT o->statusChanged(snap); });
}

void MachineEngine::postProgress()
{
    if (!streamer_) return;
    const m::JobStats& st = streamer_->stats();
    MachineJobProgress p;
    p.total = st.totalLines;
    p.sent = st.sent;
    p.acknowledged = st.acknowledged;
    p.lastAcknowledgedSourceLine = st.lastAcknowledgedSourceLine;
    p.elapsedSeconds = std::chrono::duration<double>(Clock::now() - jobStart_).count();
    if (estimating_ && !lines_.empty()) {
        // The time estimate: what follows the last acknowledged line; but the controller
        // acknowledges a line when it enters its planner, well before it is cut, so never
        // less than the job's estimate minus the time it has been moving.
        const auto at = [&](std::int64_t line) {
            const auto i = static_cast<std::size_t>(std::max<std::int64_t>(line, 0));
            return i < secondsAfterLine_.size() ? secondsAfterLine_[i] : 0.0;
        };
        const double afterAck = at(st.lastAcknowledgedSourceLine);
        const double whole = at(lines_.front().sourceLine - 1);
        p.etaSeconds = streamer_->state() == m::StreamState::Finished
                           ? 0.0
                           : std::max(afterAck, std::max(0.0, whole - motionSeconds_));
        p.etaEstimated = true;
    } else if (st.acknowledged >= 1 && st.totalLines > 0 && p.elapsedSeconds > 1.0) {
        // ETA from the rate so far, once there is enough of it to mean something.
        const double rate = static_cast<double>(st.acknowledged) / p.elapsedSeconds;
        p.etaSeconds = static_cast<double>(st.totalLines - std::min(st.totalLines, st.acknowledged)) / rate;
    }
    p.bufferedBytes = streamer_->bufferedBytes();
    p.rxBufferSize = streamer_->rxBufferSize();
    p.checking = phase_ == Phase::Checking;
    post([o = owner_, p] { Q_EMIT o->jobProgress(p); });
}

void MachineEngine::log(const m::LogEvent& e)
{
    using K = m::LogEvent::Kind;
    if (jobLog_ && logBegun_) {
        try {
            jobLog_->record(e);
        } catch (const core::Error& err) {
            jobLog_.reset();
            logBegun_ = false;
            console_.push_back(qs(std::string("# job log dropped: ") + err.what()));
        }
    }
    if (console_.size() >= kMaxConsoleBatch) {
        if (e.kind != K::StateChanged) {
            ++consoleDropped_;
            return;
        }
    }
    switch (e.kind) {
    case K::Sent: console_.push_back(qs("> " + e.text)); break;
    case K::Acknowledged: console_.push_back(QStringLiteral("< ok")); break;
    case K::Rejected:
        console_.push_back(qs("< error:" + std::to_string(e.code) + "  — " + m::describeError(e.code, info_.firmware)));
        break;
    case K::Realtime:
        if (e.code == static_cast<int>(m::Realtime::StatusQuery) && !showStatus_) break;
        console_.push_back(qs("> " + realtimeName(e.code)));
        break;
    case K::Received:
        if (!showStatus_ && !e.text.empty() && e.text.front() == '<') break;
        console_.push_back(qs("< " + e.text));
        break;
    case K::StateChanged: console_.push_back(qs("# " + e.text)); break;
    }
}

void MachineEngine::flushConsole(bool force)
{
    const auto now = Clock::now();
    if (console_.isEmpty() && consoleDropped_ == 0) return;
    if (!force && now - lastConsole_ < kConsolePeriod) return;
    lastConsole_ = now;
    QStringList lines;
    lines.swap(console_);
    if (consoleDropped_ > 0) {
        lines << QObject::tr("# … %1 more lines not shown").arg(consoleDropped_);
        consoleDropped_ = 0;
    }
    post([o = owner_, lines] { Q_EMIT o->consoleLines(lines); });
}

// ------------------------------------------------------------------------------------------

MachineWorker::MachineWorker(QObject* parent)
    : QObject(parent), streamers_(std::make_shared<std::atomic<int>>(0)), thread_(new QThread),
      engine_(new MachineEngine(this, streamers_))
{
    thread_->setObjectName(QStringLiteral("fresa machine link"));
    engine_->moveToThread(thread_);
    thread_->start();
}

MachineWorker::~MachineWorker()
{
    MachineEngine* engine = engine_;
    QMetaObject::invokeMethod(engine, [engine] { engine->shutdown(); delete engine; }, Qt::BlockingQueuedConnection);
    thread_->quit();
    thread_->wait();
    delete thread_;
}

#define FRESA_ENGINE(call)                                                                                             \
    do {                                                                                                               \
        MachineEngine* e = engine_;                                                                                    \
        QMetaObject::invokeMethod(e, [=] { e->call; }, Qt::QueuedConnection);                                         \
    } while (false)

void MachineWorker::connectTo(const MachineLink& link) { FRESA_ENGINE(connectTo(link)); }
void MachineWorker::disconnectLink() { FRESA_ENGINE(disconnectLink(true)); }
void MachineWorker::startJob(MachineJob job)
{
    MachineEngine* e = engine_;
    auto shared = std::make_shared<MachineJob>(std::move(job));
    QMetaObject::invokeMethod(e, [=] { e->startJob(std::move(*shared)); }, Qt::QueuedConnection);
}
void MachineWorker::startJob(const QString& name, std::vector<machine::StreamLine> lines, bool checkFirst, bool checkOnly)
{
    MachineJob job;
    job.name = name;
    job.lines = std::move(lines);
    job.checkFirst = checkFirst;
    job.checkOnly = checkOnly;
    startJob(std::move(job));
}
int MachineWorker::streamersCreated() const { return streamers_->load(); }
void MachineWorker::pause() { FRESA_ENGINE(pause()); }
void MachineWorker::resume() { FRESA_ENGINE(resume()); }
void MachineWorker::stop() { FRESA_ENGINE(stop()); }
void MachineWorker::continueAfterError() { FRESA_ENGINE(continueAfterError()); }
void MachineWorker::sendRealtime(machine::Realtime command) { FRESA_ENGINE(realtime(command)); }
void MachineWorker::setOverride(Override kind, int percent)
{
    for (const machine::Realtime c : overrideCommands(kind, percent)) sendRealtime(c);
}
void MachineWorker::jog(int axis, double distance, double feed)
{
    std::string line;
    try {
        line = jogCommand(axis, distance, feed);
    } catch (const core::Error& err) {
        Q_EMIT commandFailed(QString::fromStdString(err.what()));
        return;
    }
    FRESA_ENGINE(command(line, "jog"));
}
void MachineWorker::jogContinuous(int axis, int sign, double feed)
{
    // One minute of motion at `feed`, capped at 1000 mm (degrees): the release cancels it.
    const double distance = (sign < 0 ? -1.0 : 1.0) * std::min(std::max(feed, 1.0), 1000.0);
    jog(axis, distance, feed);
}
void MachineWorker::jogCancel() { sendRealtime(machine::Realtime::JogCancel); }
void MachineWorker::home() { FRESA_ENGINE(command("$H", "homing")); }
void MachineWorker::unlock() { FRESA_ENGINE(command("$X", "unlock")); }
void MachineWorker::zeroAxis(int axis)
{
    if (axis < 0 || axis > 3) {
        Q_EMIT commandFailed(tr("no axis %1 (0..3 = X Y Z A)").arg(axis));
        return;
    }
    const std::string line = std::string("G10L20P0") + kAxisLetters[axis] + "0";
    FRESA_ENGINE(command(line, "zeroing"));
}
void MachineWorker::zeroAll() { FRESA_ENGINE(command("G10L20P0X0Y0Z0A0", "zeroing")); }
void MachineWorker::sendCommand(const QString& line)
{
    const std::string text = line.toStdString();
    FRESA_ENGINE(command(text, "the command"));
}
void MachineWorker::setConsoleShowsStatus(bool show) { FRESA_ENGINE(setConsoleShowsStatus(show)); }

#undef FRESA_ENGINE

} // namespace fresa::app
