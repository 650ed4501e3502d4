// SPDX-License-Identifier: GPL-3.0-or-later
#include "fresa/machine/grbl_streamer.hpp"

#include <charconv>
#include <cmath>
#include <type_traits>
#include <variant>

namespace fresa::machine {

namespace {

// The fault of a raw line, or "" when it cleans fine; `out` gets the cleaned text.
std::string cleanInto(std::string_view raw, std::string& out)
{
    out.clear();
    bool inComment = false;
    for (const char c : raw) {
        if (inComment) {
            if (c == ')') inComment = false;
            continue;
        }
        if (c == '(') {
            inComment = true;
            continue;
        }
        if (c == ';') break;
        const auto u = static_cast<unsigned char>(c);
        if (u <= 0x20 || u == 0x7f) continue; // blanks and control characters
        if (u >= 0x80) return "non-ASCII byte outside a comment (GRBL takes 0x80..0xFF as real-time commands)";
        if (c == '?' || c == '!' || c == '~')
            return std::string("real-time command character '") + c +
                   "' outside a comment (GRBL would execute it at once, not as part of the line)";
        out.push_back(c >= 'a' && c <= 'z' ? static_cast<char>(c - 'a' + 'A') : c);
    }
    if (out == "%") out.clear(); // program delimiter; GRBL 1.1 does not accept it
    return {};
}

bool isDigitOrDot(char c)
{
    return (c >= '0' && c <= '9') || c == '.';
}

std::string lastAckText(std::int64_t line)
{
    return line > 0 ? "the last acknowledged line is source line " + std::to_string(line)
                    : "no line had been acknowledged";
}

} // namespace

bool isRealtimeByte(unsigned char c)
{
    return c == '?' || c == '!' || c == '~' || c == 0x18 || c >= 0x80;
}

std::string cleanGcodeLine(std::string_view raw)
{
    std::string out;
    const std::string fault = cleanInto(raw, out);
    if (!fault.empty()) throw core::InputError(fault);
    return out;
}

std::vector<StreamLine> prepareProgram(std::string_view text, const std::string& name)
{
    std::vector<StreamLine> lines;
    std::int64_t lineNo = 0;
    std::size_t pos = 0;
    std::string cleaned;
    while (pos < text.size()) {
        std::size_t end = text.find_first_of("\r\n", pos);
        if (end == std::string_view::npos) end = text.size();
        ++lineNo;
        const std::string fault = cleanInto(text.substr(pos, end - pos), cleaned);
        if (!fault.empty()) throw core::InputError(name, lineNo, fault);
        if (!cleaned.empty()) lines.push_back({cleaned, lineNo});
        if (end == text.size())
            pos = end;
        else if (text[end] == '\r' && end + 1 < text.size() && text[end + 1] == '\n')
            pos = end + 2;
        else
            pos = end + 1;
    }
    return lines;
}

bool isProgramPause(std::string_view text)
{
    for (std::size_t i = 0; i < text.size(); ++i) {
        if (text[i] != 'M') continue;
        std::size_t j = i + 1;
        int value = 0;
        std::size_t digits = 0;
        while (j < text.size() && text[j] >= '0' && text[j] <= '9' && digits < 4) {
            value = value * 10 + (text[j] - '0');
            ++j;
            ++digits;
        }
        // M0 and M1 only: not M01.5, not M100.
        if (digits == 0 || (j < text.size() && (text[j] == '.' || (text[j] >= '0' && text[j] <= '9')))) continue;
        if (value == 0 || value == 1) return true;
    }
    return false;
}

bool needsSendResponse(std::string_view line)
{
    if (!line.empty() && line.front() == '$') return line.substr(0, 3) != "$J=";
    for (std::size_t i = 0; i < line.size(); ++i) {
        if (line[i] != 'G') continue;
        std::size_t j = i + 1;
        while (j < line.size() && isDigitOrDot(line[j])) ++j;
        double v = 0;
        const auto r = std::from_chars(line.data() + i + 1, line.data() + j, v);
        if (r.ec != std::errc() || r.ptr != line.data() + j) continue;
        // G10 (L2/L20 offsets, grblHAL's L1/L10/L11 tool table), G28.1, G30.1 write EEPROM.
        if (std::fabs(v - 10.0) < 1e-9 || std::fabs(v - 28.1) < 1e-9 || std::fabs(v - 30.1) < 1e-9) return true;
    }
    return false;
}

const core::ParamTable<StreamerParams>& streamerParamTable()
{
    static const core::ParamTable<StreamerParams> t{
        {"rx-buffer", &StreamerParams::rxBufferSize, "bytes", 2, 1 << 20,
         "controller serial RX buffer size for character counting (GRBL 128, grblHAL 1024; $I sets it)"},
        {"status-interval", &StreamerParams::statusIntervalMs, "ms", 0, 60000,
         "status poll period; below 200 ms (5 Hz) it is raised to 200"},
        {"poll-status", &StreamerParams::pollStatus, "poll the controller's status with '?'"},
        {"read-timeout", &StreamerParams::readTimeoutMs, "ms", 0, 1000, "how long one poll step waits for input"},
        {"stop-on-error", &StreamerParams::stopOnError, "stop the job on the first error:N reply"},
        {"hold-on-error", &StreamerParams::holdOnError, "send feed hold when stopping on an error"},
        {"wait-for-idle", &StreamerParams::waitForIdle,
         "finish only when the controller reports Idle after the last acknowledgement"},
        {"link-timeout", &StreamerParams::linkTimeoutMs, "ms", 0, 600000,
         "declare the link dead after this long without a byte while a reply is due (0 = never)"}};
    return t;
}

std::string_view streamStateName(StreamState s)
{
    switch (s) {
    case StreamState::Idle:
        return "Idle";
    case StreamState::Running:
        return "Running";
    case StreamState::Paused:
        return "Paused";
    case StreamState::Stopping:
        return "Stopping";
    case StreamState::Stopped:
        return "Stopped";
    case StreamState::Finished:
        return "Finished";
    case StreamState::Error:
        return "Error";
    case StreamState::Alarm:
        return "Alarm";
    case StreamState::Disconnected:
        return "Disconnected";
    }
    return "Unknown";
}

GrblStreamer::GrblStreamer(Transport& transport, StreamerParams params, ClockFunction clock)
    : transport_(transport), params_(params), clock_(clock ? std::move(clock) : ClockFunction(&Clock::now))
{
    if (params_.rxBufferSize < 2 || params_.rxBufferSize > (1 << 20))
        throw core::UsageError("streamer: RX buffer size must be 2..1048576 bytes, got " +
                               std::to_string(params_.rxBufferSize));
    if (params_.readTimeoutMs < 0) throw core::UsageError("streamer: read timeout must be >= 0 ms");
    if (params_.statusIntervalMs < 0) throw core::UsageError("streamer: status interval must be >= 0 ms");
    if (params_.linkTimeoutMs < 0) throw core::UsageError("streamer: link timeout must be >= 0 ms");
    start_ = clock_();
    lastByteTime_ = start_;
}

std::chrono::milliseconds GrblStreamer::statusInterval() const
{
    return std::chrono::milliseconds(params_.statusIntervalMs < 200 ? 200 : params_.statusIntervalMs);
}

bool GrblStreamer::jobActive() const
{
    return state_ == StreamState::Running || state_ == StreamState::Paused || state_ == StreamState::Stopping;
}

void GrblStreamer::emit(LogEvent e)
{
    e.time = clock_() - start_;
    if (log_) log_(e);
}

void GrblStreamer::setState(StreamState s)
{
    if (s == state_) return;
    state_ = s;
    LogEvent e;
    e.kind = LogEvent::Kind::StateChanged;
    e.text = std::string(streamStateName(s));
    emit(std::move(e));
}

void GrblStreamer::failJob(StreamState s, std::string message)
{
    stats_.message = std::move(message);
    setState(s);
}

void GrblStreamer::writeBytes(std::string_view bytes)
{
    const bool wasQuiet = pending_.empty() && !statusOutstanding_;
    try {
        transport_.write(bytes);
    } catch (const DisconnectedError&) {
        throw;
    } catch (const core::Error& e) {
        setState(StreamState::Disconnected);
        stats_.message = transport_.describe() + ": " + e.what() + "; streaming stopped, " +
                         lastAckText(stats_.lastAcknowledgedSourceLine);
        throw DisconnectedError(stats_.message, stats_.lastAcknowledgedSourceLine);
    }
    if (wasQuiet) lastByteTime_ = clock_();
}

void GrblStreamer::sendRealtime(Realtime command)
{
    if (state_ == StreamState::Disconnected) return;
    const char c = static_cast<char>(command);
    writeBytes(std::string_view(&c, 1));
    if (command == Realtime::StatusQuery) {
        // A report that answers a query sent after a continue's '~' shows its effect.
        if (continueSent_ && !statusOutstanding_) continueQueried_ = true;
        statusOutstanding_ = true;
        lastStatusRequest_ = clock_();
    }
    LogEvent e;
    e.kind = LogEvent::Kind::Realtime;
    e.code = static_cast<unsigned char>(command);
    emit(std::move(e));
}

void GrblStreamer::setRxBufferSize(int bytes)
{
    if (jobActive()) throw core::UsageError("streamer: the RX buffer size cannot change while a job runs");
    if (bytes < 2 || bytes > (1 << 20))
        throw core::UsageError("streamer: RX buffer size must be 2..1048576 bytes, got " + std::to_string(bytes));
    params_.rxBufferSize = bytes;
}

void GrblStreamer::setParams(const StreamerParams& params)
{
    if (jobActive()) throw core::UsageError("streamer: the parameters cannot change while a job runs");
    if (params.readTimeoutMs < 0) throw core::UsageError("streamer: read timeout must be >= 0 ms");
    if (params.statusIntervalMs < 0) throw core::UsageError("streamer: status interval must be >= 0 ms");
    if (params.linkTimeoutMs < 0) throw core::UsageError("streamer: link timeout must be >= 0 ms");
    const int rx = params_.rxBufferSize;
    params_ = params;
    params_.rxBufferSize = rx;
}

void GrblStreamer::startJob(std::vector<StreamLine> lines)
{
    if (jobActive() || state_ == StreamState::Disconnected)
        throw core::UsageError(std::string("streamer: cannot start a job while ") +
                               std::string(streamStateName(state_)));
    for (const StreamLine& l : lines) {
        if (l.text.size() + 1 > static_cast<std::size_t>(params_.rxBufferSize))
            throw core::InputError("program", l.sourceLine,
                                   "line is " + std::to_string(l.text.size() + 1) +
                                       " bytes with its newline, more than the controller's RX buffer of " +
                                       std::to_string(params_.rxBufferSize) + " bytes");
        for (const char c : l.text)
            if (isRealtimeByte(static_cast<unsigned char>(c)) || c == '\n' || c == '\r')
                throw core::InputError("program", l.sourceLine,
                                       "line holds a real-time or line-end byte; clean it with cleanGcodeLine");
    }
    job_ = std::move(lines);
    nextLine_ = 0;
    stats_ = JobStats{};
    stats_.totalLines = job_.size();
    idleSeenAfterLastAck_ = false;
    resetSent_ = false;
    errorResumable_ = false;
    continueSent_ = continueQueried_ = false;
    setState(StreamState::Running);
    sendStep();
}

void GrblStreamer::pause()
{
    if (state_ != StreamState::Running) return;
    sendRealtime(Realtime::FeedHold);
    setState(StreamState::Paused);
}

void GrblStreamer::resume()
{
    if (heldByController()) {
        continueSent_ = true;
        continueQueried_ = false;
        sendRealtime(Realtime::CycleStart);
        return;
    }
    if (state_ != StreamState::Paused) return;
    sendRealtime(Realtime::CycleStart);
    setState(StreamState::Running);
}

bool GrblStreamer::heldByController() const noexcept
{
    return state_ == StreamState::Running && !continueSent_ && tracker_.status().state == MachineState::Hold;
}

void GrblStreamer::resumeAfterError()
{
    if (state_ != StreamState::Error || !errorResumable_)
        throw core::UsageError("streamer: resumeAfterError() needs a job stopped by an error:N reply");
    errorResumable_ = false;
    stats_.message.clear();
    if (params_.holdOnError) sendRealtime(Realtime::CycleStart);
    setState(StreamState::Running);
}

void GrblStreamer::stop()
{
    if (state_ == StreamState::Error && errorResumable_) {
        // The job holds after error:N (holdOnError): the same hold-then-reset ending.
        errorResumable_ = false;
        resetSent_ = false;
        const std::string why = stats_.message;
        setState(StreamState::Stopping);
        stats_.message = why + (why.empty() ? "" : " ") + "Stopped by the user.";
        if (!params_.pollStatus || !params_.holdOnError) {
            sendRealtime(Realtime::SoftReset);
            resetSent_ = true;
        }
        return;
    }
    if (state_ != StreamState::Running && state_ != StreamState::Paused) return;
    if (state_ == StreamState::Running) sendRealtime(Realtime::FeedHold);
    resetSent_ = false;
    stats_.message = "stopped by the user; " + lastAckText(stats_.lastAcknowledgedSourceLine);
    setState(StreamState::Stopping);
    if (!params_.pollStatus) {
        // No status to wait for the hold to complete: reset at once.
        sendRealtime(Realtime::SoftReset);
        resetSent_ = true;
    }
}

void GrblStreamer::queueCommand(std::string_view line, std::function<void(const CommandResult&)> done)
{
    if (jobActive()) throw core::UsageError("streamer: commands cannot be sent while a job is running");
    if (state_ == StreamState::Disconnected) throw core::UsageError("streamer: the link is disconnected");
    commands_.push_back({cleanGcodeLine(line), std::move(done)});
}

CommandResult GrblStreamer::runCommand(std::string_view line, std::chrono::milliseconds timeout)
{
    std::optional<CommandResult> result;
    queueCommand(line, [&](const CommandResult& r) { result = r; });
    const auto deadline = clock_() + timeout;
    while (!result) {
        if (clock_() > deadline) {
            // Forget the command so a late reply is not taken for the next one's.
            commands_.clear();
            throw core::Error(transport_.describe() + ": no reply to '" + cleanGcodeLine(line) + "' within " +
                              std::to_string(timeout.count()) + " ms");
        }
        poll();
    }
    return *result;
}

ControllerInfo GrblStreamer::identify(std::chrono::milliseconds timeout)
{
    const CommandResult r = runCommand("$I", timeout);
    ControllerInfo info;
    info.firmware = firmware_;
    for (const GrblMessage& m : r.responses) {
        if (const auto* v = std::get_if<VersionMessage>(&m)) info.version = v->version;
        if (const auto* o = std::get_if<OptionsMessage>(&m)) {
            info.options = o->codes;
            info.plannerBlocks = o->plannerBlocks;
            info.rxBufferSize = o->rxBufferSize;
        }
        if (const auto* a = std::get_if<AxesMessage>(&m)) {
            info.axisCount = a->count;
            info.axisLetters = a->letters;
            info.firmware = Firmware::GrblHal; // only grblHAL reports [AXS:]
        }
        if (const auto* f = std::get_if<FeedbackMessage>(&m))
            if (f->tag == "FIRMWARE" && f->body.find("grblHAL") != std::string::npos) info.firmware = Firmware::GrblHal;
    }
    firmware_ = info.firmware;
    if (info.rxBufferSize && *info.rxBufferSize >= 2 && *info.rxBufferSize <= (1 << 20))
        params_.rxBufferSize = *info.rxBufferSize;
    return info;
}

bool GrblStreamer::awaitWelcome(std::chrono::milliseconds timeout)
{
    const int before = welcomeCount_;
    const auto deadline = clock_() + timeout;
    while (welcomeCount_ == before && state_ != StreamState::Disconnected) {
        if (clock_() > deadline) return false;
        readStep(std::chrono::milliseconds(params_.readTimeoutMs > 0 ? params_.readTimeoutMs : 1));
    }
    return welcomeCount_ != before;
}

bool GrblStreamer::sendStep()
{
    if (state_ == StreamState::Disconnected) return false;
    if (!pending_.empty() && pending_.front().exclusive) return false; // send-response: wait for the reply
    const std::size_t capacity = static_cast<std::size_t>(params_.rxBufferSize);

    if (state_ == StreamState::Running) {
        // Batch every line that fits into one write; account for them only once written.
        std::string batch;
        const std::size_t first = nextLine_;
        std::size_t buffered = bufferedBytes_;
        std::size_t count = 0;
        bool exclusive = false;
        while (first + count < job_.size()) {
            const StreamLine& l = job_[first + count];
            const std::size_t bytes = l.text.size() + 1;
            exclusive = needsSendResponse(l.text);
            // '$' commands are refused (error:8) unless the machine is Idle: wait for a
            // status report saying so after the last reply.
            const bool needsIdle = exclusive && l.text.front() == '$' && params_.pollStatus;
            if (exclusive && (!pending_.empty() || count > 0 || (needsIdle && !idleSeenAfterLastAck_))) {
                exclusive = false;
                break;
            }
            if (buffered + bytes > capacity) {
                exclusive = false;
                break;
            }
            batch += l.text;
            batch += '\n';
            buffered += bytes;
            ++count;
            if (exclusive) break;
        }
        if (count == 0) return false;
        writeBytes(batch);
        for (std::size_t k = 0; k < count; ++k) {
            const std::size_t i = first + k;
            const StreamLine& l = job_[i];
            const std::size_t bytes = l.text.size() + 1;
            pending_.push_back({false, i, bytes, exclusive && k + 1 == count});
            idleSeenAfterLastAck_ = false;
            bufferedBytes_ += bytes;
            ++stats_.sent;
            stats_.bytesSent += bytes;
            LogEvent e;
            e.kind = LogEvent::Kind::Sent;
            e.index = i;
            e.sourceLine = l.sourceLine;
            e.text = l.text;
            emit(std::move(e));
        }
        nextLine_ = first + count;
        if (bufferedBytes_ > stats_.maxBufferedBytes) stats_.maxBufferedBytes = bufferedBytes_;
        return true;
    }

    if (jobActive() || !pending_.empty() || activeCommand_ || commands_.empty()) return false;
    QueuedCommand cmd = std::move(commands_.front());
    commands_.pop_front();
    const std::size_t bytes = cmd.text.size() + 1;
    if (bytes > capacity) {
        CommandResult r;
        r.command = cmd.text;
        r.errorCode = 11; // what GRBL itself answers for an over-long line
        if (cmd.done) cmd.done(r);
        return false;
    }
    writeBytes(cmd.text + "\n");
    pending_.push_back({true, 0, bytes, true});
    bufferedBytes_ += bytes;
    activeResult_ = CommandResult{};
    activeResult_.command = cmd.text;
    LogEvent e;
    e.kind = LogEvent::Kind::Sent;
    e.command = true;
    e.text = cmd.text;
    activeCommand_ = std::move(cmd);
    emit(std::move(e));
    return true;
}

void GrblStreamer::readStep(std::chrono::milliseconds timeout)
{
    char buf[4096];
    std::size_t n = 0;
    try {
        n = transport_.read(buf, sizeof buf, timeout);
    } catch (const core::Error& e) {
        setState(StreamState::Disconnected);
        stats_.message = transport_.describe() + ": " + e.what() + "; streaming stopped, " +
                         lastAckText(stats_.lastAcknowledgedSourceLine);
        throw DisconnectedError(stats_.message, stats_.lastAcknowledgedSourceLine);
    }
    const auto now = clock_();
    if (n > 0) {
        lastByteTime_ = now;
        lines_.clear();
        reader_.feed(std::string_view(buf, n), lines_);
        for (const std::string& l : lines_) {
            handleLine(l);
            if (state_ == StreamState::Disconnected) return;
        }
        return;
    }
    const bool replyDue = !pending_.empty() || statusOutstanding_;
    if (params_.linkTimeoutMs > 0 && replyDue &&
        now - lastByteTime_ > std::chrono::milliseconds(params_.linkTimeoutMs)) {
        setState(StreamState::Disconnected);
        stats_.message = transport_.describe() + ": no reply for " + std::to_string(params_.linkTimeoutMs) +
                         " ms; streaming stopped, " + lastAckText(stats_.lastAcknowledgedSourceLine);
        throw DisconnectedError(stats_.message, stats_.lastAcknowledgedSourceLine);
    }
}

void GrblStreamer::acknowledge(bool ok, int code)
{
    if (pending_.empty()) {
        ++stats_.unexpectedAcks;
        return;
    }
    const Pending p = pending_.front();
    pending_.pop_front();
    bufferedBytes_ -= p.bytes;

    if (p.command) {
        activeResult_.ok = ok;
        activeResult_.errorCode = ok ? 0 : code;
        LogEvent e;
        e.kind = ok ? LogEvent::Kind::Acknowledged : LogEvent::Kind::Rejected;
        e.command = true;
        e.text = activeResult_.command;
        e.code = activeResult_.errorCode;
        emit(std::move(e));
        std::optional<QueuedCommand> cmd = std::move(activeCommand_);
        activeCommand_.reset();
        CommandResult result = std::move(activeResult_);
        activeResult_ = CommandResult{};
        if (cmd && cmd->done) cmd->done(result);
        return;
    }

    const StreamLine& l = job_[p.index];
    ++stats_.acknowledged;
    stats_.lastAcknowledgedSourceLine = l.sourceLine;
    idleSeenAfterLastAck_ = false;
    LogEvent e;
    e.kind = ok ? LogEvent::Kind::Acknowledged : LogEvent::Kind::Rejected;
    e.index = p.index;
    e.sourceLine = l.sourceLine;
    e.text = l.text;
    e.code = ok ? 0 : code;
    emit(std::move(e));
    if (!ok) {
        ++stats_.rejected;
        JobError err{p.index, l.sourceLine, l.text, code, describeError(code, firmware_)};
        stats_.errors.push_back(err);
        if (params_.stopOnError && (state_ == StreamState::Running || state_ == StreamState::Paused)) {
            if (params_.holdOnError) sendRealtime(Realtime::FeedHold);
            errorResumable_ = true;
            failJob(StreamState::Error, "source line " + std::to_string(l.sourceLine) + " '" + l.text +
                                            "' was rejected with " + err.message + " Streaming stopped" +
                                            (params_.holdOnError ? " and feed hold sent." : "."));
            return;
        }
    }
    const bool allAcked = nextLine_ == job_.size() && pending_.empty();
    if (state_ == StreamState::Running && allAcked && !(params_.waitForIdle && params_.pollStatus))
        setState(StreamState::Finished);
}

void GrblStreamer::handleLine(const std::string& raw)
{
    GrblMessage msg = parseGrblLine(raw);
    if (const auto* err = std::get_if<ErrorMessage>(&msg)) {
        acknowledge(false, err->code);
        return;
    }
    if (std::holds_alternative<OkMessage>(msg)) {
        acknowledge(true, 0);
        return;
    }

    if (jobActive()) ++stats_.pushMessages;
    {
        LogEvent e;
        e.kind = LogEvent::Kind::Received;
        e.text = raw;
        emit(std::move(e));
    }
    const bool isStatus = std::holds_alternative<StatusReport>(msg);
    if (activeCommand_ && !isStatus) {
        activeResult_.responses.push_back(msg);
        activeResult_.rawResponses.push_back(raw);
    }

    if (const auto* r = std::get_if<StatusReport>(&msg)) {
        statusOutstanding_ = false;
        if (continueQueried_) continueSent_ = continueQueried_ = false;
        const MachineStatus& s = tracker_.update(*r);
        if (pending_.empty() && r->state == MachineState::Idle) idleSeenAfterLastAck_ = true;
        // GRBL may hold fewer bytes than announced (grblHAL's ring keeps one slot free):
        // an idle controller with nothing outstanding reports its true free space.
        if (pending_.empty() && !jobActive() && r->rxBytesFree && *r->rxBytesFree >= 2 &&
            *r->rxBytesFree < params_.rxBufferSize)
            params_.rxBufferSize = *r->rxBytesFree;
        if (state_ == StreamState::Running && nextLine_ == job_.size() && pending_.empty() &&
            r->state == MachineState::Idle)
            setState(StreamState::Finished);
        else if (state_ == StreamState::Stopping && !resetSent_ &&
                 ((r->state == MachineState::Hold && r->subState.value_or(0) == 0) || r->state == MachineState::Idle ||
                  r->state == MachineState::Alarm || r->state == MachineState::Check)) {
            sendRealtime(Realtime::SoftReset);
            resetSent_ = true;
        } else if ((state_ == StreamState::Running || state_ == StreamState::Paused) &&
                   r->state == MachineState::Alarm) {
            failJob(StreamState::Alarm,
                    "the controller is in Alarm state; " + lastAckText(stats_.lastAcknowledgedSourceLine));
        }
        if (statusCb_) statusCb_(s);
        return;
    }
    if (const auto* a = std::get_if<AlarmMessage>(&msg)) {
        stats_.alarmCode = a->code;
        if (state_ == StreamState::Stopping && resetSent_) return; // the reset we sent; the banner ends it
        failJob(StreamState::Alarm, describeAlarm(a->code, firmware_) + " Streaming stopped; " +
                                        lastAckText(stats_.lastAcknowledgedSourceLine) + ".");
        return;
    }
    if (const auto* w = std::get_if<WelcomeMessage>(&msg)) {
        // The controller restarted: its RX buffer and planner are empty, nothing pending
        // will be answered.
        firmware_ = w->grblHal ? Firmware::GrblHal : Firmware::Grbl;
        ++welcomeCount_;
        tracker_.reset();
        pending_.clear();
        bufferedBytes_ = 0;
        statusOutstanding_ = false;
        if (activeCommand_) {
            std::optional<QueuedCommand> cmd = std::move(activeCommand_);
            activeCommand_.reset();
            CommandResult result = std::move(activeResult_);
            activeResult_ = CommandResult{};
            result.ok = false;
            if (cmd->done) cmd->done(result);
        }
        if (state_ == StreamState::Stopping) {
            setState(StreamState::Stopped);
        } else if (state_ == StreamState::Running || state_ == StreamState::Paused) {
            failJob(StreamState::Error,
                    "the controller reset itself during the job; " + lastAckText(stats_.lastAcknowledgedSourceLine));
        }
        return;
    }
}

void GrblStreamer::statusStep()
{
    if (!params_.pollStatus || state_ == StreamState::Disconnected) return;
    const auto now = clock_();
    const auto interval = statusInterval();
    if (!lastStatusRequest_) {
        sendRealtime(Realtime::StatusQuery);
        return;
    }
    const auto elapsed = now - *lastStatusRequest_;
    // A lost report (e.g. across a reset) must not stop polling: re-ask after 5 periods.
    if ((!statusOutstanding_ && elapsed >= interval) || elapsed >= 5 * interval) sendRealtime(Realtime::StatusQuery);
}

bool GrblStreamer::poll()
{
    if (state_ == StreamState::Disconnected) return false;
    // Just sent: look at the input without waiting, the next step may send more.
    const bool sent = sendStep();
    readStep(sent ? std::chrono::milliseconds(0) : std::chrono::milliseconds(params_.readTimeoutMs));
    if (state_ == StreamState::Disconnected) return false;
    sendStep();
    statusStep();
    return jobActive() || activeCommand_.has_value() || !commands_.empty();
}

StreamState GrblStreamer::runToCompletion(std::chrono::milliseconds timeout)
{
    const auto deadline = clock_() + timeout;
    while (clock_() <= deadline) {
        poll();
        const bool busy = state_ == StreamState::Running || state_ == StreamState::Stopping ||
                          activeCommand_.has_value() || !commands_.empty();
        if (!busy) break;
    }
    return state_;
}

} // namespace fresa::machine
