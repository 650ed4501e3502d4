// Fresa — streaming G-code to a GRBL 1.1 / grblHAL controller (character counting).
//
// SPDX-License-Identifier: GPL-3.0-or-later
//
// GRBL's "character-counting" streaming protocol: the sender keeps, for every line sent and
// not yet acknowledged, its length INCLUDING the '\n', and sends the next line only while
// the sum plus that line's length fits in the controller's serial RX buffer (128 bytes for
// GRBL, 1024 by default for grblHAL, or the value $I reports in [OPT:..,..,rx]). Each "ok"
// or "error:N" acknowledges the oldest unacknowledged line. Everything else the controller
// sends is a push message (status reports, [MSG:], [GC:], ALARM:, settings lines,
// ">...:ok" startup-line results, the welcome banner) and is never counted.
// Real-time commands (? ! ~ 0x18 0x84 0x85 0x90..0xA1) are single bytes that GRBL picks out
// of the stream before the RX buffer: they are never counted either. Status polling uses
// '?', at most 5 Hz.
//
// Settings and EEPROM-writing commands ($ commands, G10 L2/L20, G28.1, G30.1) use
// send-response: the streamer waits until every earlier line is acknowledged, sends the
// command alone and sends nothing else until its reply arrives (GRBL disables interrupts
// while writing EEPROM and would drop incoming bytes).
//
// GrblStreamer is a single-threaded step machine: the caller calls poll() repeatedly (the
// GUI from its worker thread, the CLI in a loop); each call reads with a short timeout,
// processes complete lines and sends what fits. No threads, no hidden timers: time comes
// from the clock given to the constructor, so a simulated clock makes runs reproducible.
#pragma once

#include "fresa/core/error.hpp"
#include "fresa/core/params.hpp"
#include "fresa/machine/grbl_codes.hpp"
#include "fresa/machine/grbl_messages.hpp"
#include "fresa/machine/transport.hpp"

#include <chrono>
#include <cstddef>
#include <cstdint>
#include <deque>
#include <functional>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace fresa::machine {

/// GRBL 1.1 real-time command bytes (grblHAL uses the same values).
enum class Realtime : unsigned char {
    StatusQuery = '?',
    CycleStart = '~',
    FeedHold = '!',
    SoftReset = 0x18,
    SafetyDoor = 0x84,
    JogCancel = 0x85,
    FeedOverrideReset = 0x90,
    FeedOverridePlus10 = 0x91,
    FeedOverrideMinus10 = 0x92,
    FeedOverridePlus1 = 0x93,
    FeedOverrideMinus1 = 0x94,
    RapidOverride100 = 0x95,
    RapidOverride50 = 0x96,
    RapidOverride25 = 0x97,
    SpindleOverrideReset = 0x99,
    SpindleOverridePlus10 = 0x9A,
    SpindleOverrideMinus10 = 0x9B,
    SpindleOverridePlus1 = 0x9C,
    SpindleOverrideMinus1 = 0x9D,
    SpindleStopToggle = 0x9E,
    FloodToggle = 0xA0,
    MistToggle = 0xA1,
};

/// True for the bytes GRBL 1.1 treats as real-time commands ('?', '!', '~', 0x18 and the
/// extended set 0x80..0xFF it reserves); they must never appear inside a streamed line.
bool isRealtimeByte(unsigned char c);

/// One line to stream: the cleaned text (no comments, no blanks, upper case, no newline)
/// and the 1-based line number in the source file it came from.
struct StreamLine {
    std::string text;
    std::int64_t sourceLine = 0;
    bool operator==(const StreamLine&) const = default;
};

/// GRBL-cleans one source line: drops "( ... )" and "; ..." comments, all blanks and
/// control characters, a lone '%' program delimiter, and upper-cases the rest. Returns ""
/// for a line with nothing left to send. Throws core::InputError (without a file name)
/// when the line holds a real-time command character ('?', '!', '~') or a non-ASCII byte
/// outside comments: GRBL would execute it at once instead of as part of the line.
std::string cleanGcodeLine(std::string_view raw);

/// Splits a program into lines (at "\n", "\r\n" or "\r"), cleans each and drops the empty
/// ones, keeping each line's 1-based source line number. `name` goes into error messages:
/// core::InputError(name, line, fault) for the faults cleanGcodeLine rejects.
std::vector<StreamLine> prepareProgram(std::string_view text, const std::string& name = "program");

/// True when a cleaned line (cleanGcodeLine) holds M0 or M1 (also written M00, M01): a
/// program pause, where GRBL holds until cycle start (a manual tool change in Fresa's
/// programs for controllers without M6, "T<n>M0").
bool isProgramPause(std::string_view cleanedLine);

/// True when a cleaned line must be sent in send-response mode: every '$' command except
/// "$J=" jogs (settings, $$, $#, $G, $I, $N, $C, $X, $H, $RST=, $SLP, ...) and the blocks
/// that write EEPROM (G10 L2/L20, G28.1, G30.1).
bool needsSendResponse(std::string_view cleanedLine);

/// Tunables of the streamer. Times in milliseconds.
struct StreamerParams {
    int rxBufferSize = 128;     ///< controller RX buffer, bytes (GRBL 128, grblHAL 1024)
    int statusIntervalMs = 200; ///< status poll period; values below 200 (5 Hz) are raised to 200
    bool pollStatus = true;     ///< send '?' every statusIntervalMs
    int readTimeoutMs = 10;     ///< how long one poll() waits for input
    bool stopOnError = true;    ///< error:N mid-job stops the job (false: collect all, for $C runs)
    bool holdOnError = true;    ///< send feed hold '!' when stopping on an error
    bool waitForIdle = true;    ///< Finished only when a status report after the last ack says Idle
    int linkTimeoutMs = 0;      ///< 0 = off; else no byte for this long while waiting = disconnected
};

/// Flags, units, ranges and help for StreamerParams (CLI `fresa send`, GUI panel).
const core::ParamTable<StreamerParams>& streamerParamTable();

/// Where a job (or the streamer) is.
enum class StreamState {
    Idle,         ///< no job
    Running,      ///< streaming
    Paused,       ///< feed hold sent by pause(); nothing new is sent until resume()
    Stopping,     ///< stop(): feed hold, then soft reset once the controller held
    Stopped,      ///< the job was stopped by the user; the controller was reset
    Finished,     ///< every line acknowledged (and the machine Idle, see waitForIdle)
    Error,        ///< error:N with stopOnError, or the controller reset itself mid-job
    Alarm,        ///< the controller raised an alarm
    Disconnected, ///< the transport failed; see DisconnectedError
};
std::string_view streamStateName(StreamState s);

/// The link failed while streaming. Thrown by poll() (the only exception poll() lets out,
/// besides std::bad_alloc); the message names the link, the fault and the last
/// acknowledged source line, the line to resume after.
class DisconnectedError : public core::Error {
public:
    DisconnectedError(const std::string& message, std::int64_t lastAcknowledgedSourceLine)
        : core::Error(message), lastAcknowledged_(lastAcknowledgedSourceLine)
    {
    }
    /// 0 when no line had been acknowledged.
    std::int64_t lastAcknowledgedSourceLine() const noexcept { return lastAcknowledged_; }

private:
    std::int64_t lastAcknowledged_ = 0;
};

/// One rejected line of the job.
struct JobError {
    std::size_t index = 0;       ///< 0-based index into the job's StreamLines
    std::int64_t sourceLine = 0; ///< 1-based source line number
    std::string text;            ///< the cleaned line
    int code = 0;                ///< GRBL error code
    std::string message;         ///< describeError(code)
};

/// Counters of the current (or last) job.
struct JobStats {
    std::size_t totalLines = 0;
    std::size_t sent = 0;         ///< job lines written to the transport
    std::size_t acknowledged = 0; ///< job lines answered by ok or error:N
    std::size_t rejected = 0;     ///< of those, answered by error:N
    /// Source line of the last acknowledged job line (0 = none); lines are acknowledged in
    /// order, so every line up to it was answered.
    std::int64_t lastAcknowledgedSourceLine = 0;
    std::size_t bytesSent = 0;        ///< job bytes including newlines (real-time bytes excluded)
    std::size_t maxBufferedBytes = 0; ///< the largest unacknowledged byte count seen
    std::size_t pushMessages = 0;     ///< non-acknowledgement lines received during the job
    std::size_t unexpectedAcks = 0;   ///< acks with nothing outstanding (a counting bug if ever > 0)
    std::vector<JobError> errors;     ///< every rejected line, in order
    std::optional<int> alarmCode;     ///< set when an alarm ended the job
    std::string message;              ///< why the job ended when not Finished, for the user
};

/// One entry of the job log, reported through the log callback as it happens.
struct LogEvent {
    enum class Kind {
        Sent,         ///< a job or command line was written
        Acknowledged, ///< ok for a line
        Rejected,     ///< error:N for a line
        Realtime,     ///< a real-time byte was written (code holds it)
        Received,     ///< a push line (status reports included), text is the raw line
        StateChanged, ///< text is the new StreamState name
    };
    Kind kind = Kind::Sent;
    bool command = false;        ///< the line came from runCommand()/queueCommand(), not the job
    std::size_t index = 0;       ///< job line index (job lines only)
    std::int64_t sourceLine = 0; ///< job lines only
    std::string text;
    int code = 0;                               ///< error code (Rejected) or real-time byte (Realtime)
    std::chrono::steady_clock::duration time{}; ///< clock time since the streamer was made
};

/// The reply to a send-response command.
struct CommandResult {
    std::string command; ///< the cleaned line sent
    bool ok = false;     ///< "ok" (false: "error:N")
    int errorCode = 0;
    std::vector<GrblMessage> responses; ///< push lines received between sending and the reply (status reports excluded)
    std::vector<std::string> rawResponses;
};

/// What $I told about the controller.
struct ControllerInfo {
    Firmware firmware = Firmware::Grbl;
    std::string version; ///< from [VER:..]
    std::string options; ///< option letters from [OPT:..]
    std::optional<int> plannerBlocks;
    std::optional<int> rxBufferSize; ///< bytes, from [OPT:..]
    std::optional<int> axisCount;    ///< from [AXS:..] (grblHAL)
    std::string axisLetters;         ///< "XYZA"
};

class GrblStreamer {
public:
    using Clock = std::chrono::steady_clock;
    using ClockFunction = std::function<Clock::time_point()>;
    using LogCallback = std::function<void(const LogEvent&)>;

    /// `transport` must outlive the streamer. `clock` defaults to steady_clock::now; tests
    /// pass the simulator's clock. Throws core::UsageError when params are out of range
    /// (rxBufferSize < 2 or > 1 MiB, readTimeoutMs < 0, statusIntervalMs < 0).
    explicit GrblStreamer(Transport& transport, StreamerParams params = {}, ClockFunction clock = {});

    /// Reads until the controller's welcome line arrives (it prints one when it starts or
    /// resets; an Arduino-based GRBL also restarts when the port opens, and bytes sent
    /// before its banner are lost). Call it right after connecting, before anything else.
    /// Returns false when no banner came within `timeout` (some boards do not reset on
    /// connect: then send Realtime::SoftReset and wait again). Status polling stays off.
    bool awaitWelcome(std::chrono::milliseconds timeout = std::chrono::seconds(3));
    /// How many welcome lines were seen so far.
    int welcomeCount() const noexcept { return welcomeCount_; }

    // --- job control ---------------------------------------------------------------------
    /// Starts streaming `lines` (from prepareProgram). Allowed when no job is active
    /// (state Idle, Stopped, Finished, Error or Alarm); throws core::UsageError otherwise,
    /// and core::InputError when a line cannot fit the RX buffer (length + 1 > rxBufferSize)
    /// or holds a real-time byte. Resets the job statistics.
    void startJob(std::vector<StreamLine> lines);
    /// Feed hold ('!'); Running -> Paused. No-op in other states.
    void pause();
    /// Cycle start ('~'): Paused -> Running; or, while heldByController(), lets the
    /// controller go on after an M0 program pause (a manual tool change) or a hold from the
    /// machine's own button. No-op in other states.
    void resume();
    /// True while the job is Running but the controller holds (Hold in its last status
    /// report) without pause() having asked for it: an M0 in the program, or the machine's
    /// feed-hold button. False again from resume() until a status report shows a new hold.
    bool heldByController() const noexcept;
    /// After Error from an error:N reply (the GUI asked "continue?"): cycle start if a hold
    /// was sent, then stream on from the next unsent line. core::UsageError in other states.
    void resumeAfterError();
    /// Ends the job: feed hold, then (once a status report shows Hold:0 or the machine is
    /// not moving) a soft reset, so the controller keeps its position. Running/Paused ->
    /// Stopping -> Stopped. Unsent lines are dropped; stats keep the last acknowledged line.
    /// In Error after an error:N (the operator chose "stop" rather than resumeAfterError()),
    /// it resets the controller the same way (the lines already buffered are flushed) and
    /// the state becomes Stopped.
    void stop();
    /// True in Error when resumeAfterError() may continue the job (an error:N reply with
    /// stopOnError; not after a controller reset or a disconnect).
    bool errorResumable() const noexcept { return state_ == StreamState::Error && errorResumable_; }
    /// Writes one real-time byte now (never counted, never queued).
    void sendRealtime(Realtime command);

    // --- send-response commands ------------------------------------------------------------
    /// Queues a command (cleaned with cleanGcodeLine) to be sent in send-response mode when
    /// the link is quiet; `done` is called from poll() with the reply. Allowed when no job
    /// is Running/Paused/Stopping (core::UsageError otherwise).
    void queueCommand(std::string_view line, std::function<void(const CommandResult&)> done = {});
    /// Sends one command in send-response mode and polls until its reply arrives. Throws
    /// core::Error when no reply came within `timeout`, DisconnectedError on link failure.
    CommandResult runCommand(std::string_view line, std::chrono::milliseconds timeout = std::chrono::seconds(5));
    /// Runs "$I", parses [VER:], [OPT:], [AXS:], and adopts the RX buffer size it reports
    /// (and the firmware family from the welcome line seen earlier, if any).
    ControllerInfo identify(std::chrono::milliseconds timeout = std::chrono::seconds(5));
    /// Sets the RX buffer size used for counting (bytes, >= 2). Only while no job is active.
    void setRxBufferSize(int bytes);
    /// Replaces the parameters (e.g. no stop on error for a $C check pass). Only while no
    /// job is active (core::UsageError otherwise, and for values out of range). The RX
    /// buffer size stays the one in use (identify() or setRxBufferSize() may have set it).
    void setParams(const StreamerParams& params);

    // --- the step machine ------------------------------------------------------------------
    /// One step: send what fits, read for at most readTimeoutMs, process every complete
    /// line, poll status when due. Returns true while there is work in progress (a job
    /// Running/Stopping, or commands outstanding). Throws DisconnectedError when the
    /// transport fails (state becomes Disconnected; later calls return false at once).
    bool poll();
    /// Polls until the job leaves Running/Stopping (Finished, Paused, Stopped, Error, Alarm)
    /// or `timeout` passes on the streamer's clock; returns the state then.
    StreamState runToCompletion(std::chrono::milliseconds timeout);

    // --- observation -----------------------------------------------------------------------
    StreamState state() const noexcept { return state_; }
    const JobStats& stats() const noexcept { return stats_; }
    const MachineStatus& machineStatus() const noexcept { return tracker_.status(); }
    Firmware firmware() const noexcept { return firmware_; }
    int rxBufferSize() const noexcept { return params_.rxBufferSize; }
    /// Bytes sent and not yet acknowledged (always <= rxBufferSize()).
    std::size_t bufferedBytes() const noexcept { return bufferedBytes_; }
    /// Called synchronously from poll()/the control calls for every LogEvent.
    void setLogCallback(LogCallback cb) { log_ = std::move(cb); }
    /// Called for every status report received, after the tracker folded it in.
    void setStatusCallback(std::function<void(const MachineStatus&)> cb) { statusCb_ = std::move(cb); }

private:
    struct Pending {
        bool command = false;
        std::size_t index = 0;  ///< job line index, or command queue serial
        std::size_t bytes = 0;  ///< length + 1
        bool exclusive = false; ///< send-response: nothing else until acknowledged
    };
    struct QueuedCommand {
        std::string text;
        std::function<void(const CommandResult&)> done;
    };

    bool sendStep(); ///< true when it wrote something
    void readStep(std::chrono::milliseconds timeout);
    void handleLine(const std::string& raw);
    void acknowledge(bool ok, int code);
    void statusStep();
    void setState(StreamState s);
    void emit(LogEvent e);
    void writeBytes(std::string_view bytes);
    void failJob(StreamState s, std::string message);
    bool jobActive() const;
    std::chrono::milliseconds statusInterval() const;

    Transport& transport_;
    StreamerParams params_;
    ClockFunction clock_;
    Clock::time_point start_;
    LogCallback log_;
    std::function<void(const MachineStatus&)> statusCb_;

    StreamState state_ = StreamState::Idle;
    Firmware firmware_ = Firmware::Grbl;
    std::vector<StreamLine> job_;
    std::size_t nextLine_ = 0;
    std::deque<Pending> pending_;
    std::size_t bufferedBytes_ = 0;
    std::deque<QueuedCommand> commands_;
    std::optional<QueuedCommand> activeCommand_;
    CommandResult activeResult_;
    JobStats stats_;
    LineReader reader_;
    StatusTracker tracker_;

    std::optional<Clock::time_point> lastStatusRequest_;
    bool statusOutstanding_ = false;
    Clock::time_point lastByteTime_{};
    bool idleSeenAfterLastAck_ = false;
    bool resetSent_ = false;
    bool errorResumable_ = false;
    bool continueSent_ = false;    ///< resume() sent '~' for a controller hold
    bool continueQueried_ = false; ///< a status query went out after it; its report clears both
    int welcomeCount_ = 0;
    std::vector<std::string> lines_; ///< scratch for readStep
};

} // namespace fresa::machine
