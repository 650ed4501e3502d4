// SPDX-License-Identifier: GPL-3.0-or-later
#include "fresa/machine/sim_grbl.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstring>

namespace fresa::machine {

namespace {

constexpr int kOk = 0;

std::string fmt3(double v)
{
    char buf[64];
    if (std::fabs(v) < 0.0005) v = 0.0; // no "-0.000"
    const auto r = std::to_chars(buf, buf + sizeof buf, v, std::chars_format::fixed, 3);
    return std::string(buf, r.ptr);
}

std::string fmt0(double v)
{
    char buf[64];
    const auto r = std::to_chars(buf, buf + sizeof buf, std::round(v), std::chars_format::fixed, 0);
    return std::string(buf, r.ptr);
}

bool near(double a, double b)
{
    return std::fabs(a - b) < 1e-6;
}

struct Word {
    char letter;
    double value;
};

} // namespace

SimGrbl::SimGrbl(SimGrblConfig config) : config_(std::move(config))
{
    nAxes_ = std::clamp(static_cast<int>(config_.axes.size()), 1, 6);
    if (config_.rxBufferSize < 1) config_.rxBufferSize = 1;
    if (config_.plannerBlocks < 1) config_.plannerBlocks = 1;
    settings_ = {{0, "10"},         {1, "25"},         {2, "0"},          {3, "0"},
                 {4, "0"},          {5, "0"},          {6, "0"},          {10, config_.reportWorkPosition ? "0" : "1"},
                 {11, "0.010"},     {12, "0.002"},     {13, "0"},         {20, config_.softLimits ? "1" : "0"},
                 {21, "0"},         {22, "1"},         {23, "0"},         {24, "25.000"},
                 {25, "500.000"},   {26, "250"},       {27, "1.000"},     {30, "24000"},
                 {31, "0"},         {32, "0"},         {100, "400.000"},  {101, "400.000"},
                 {102, "400.000"},  {103, "88.889"},   {110, "5000.000"}, {111, "5000.000"},
                 {112, "2000.000"}, {113, "7200.000"}, {120, "500.000"},  {121, "500.000"},
                 {122, "300.000"},  {123, "1000.000"}, {130, "400.000"},  {131, "300.000"},
                 {132, "100.000"},  {133, "0.000"}};
    banner();
}

std::string SimGrbl::describe() const
{
    return config_.grblHal ? "simulated grblHAL 1.1f" : "simulated GRBL 1.1h";
}

void SimGrbl::output(const std::string& line)
{
    out_ += line + "\r\n";
}

void SimGrbl::banner()
{
    out_ += "\r\n";
    output(config_.grblHal ? "GrblHAL 1.1f ['$' or '$HELP' for help]" : "Grbl 1.1h ['$' for help]");
    if (state_ == MachineState::Alarm) output("[MSG:'$H'|'$X' to unlock]");
}

AxisVector SimGrbl::position() const
{
    AxisVector v;
    for (int i = 0; i < nAxes_; ++i) v[v.count++] = pos_[static_cast<std::size_t>(i)];
    return v;
}

std::array<double, 6> SimGrbl::activeOffset() const
{
    std::array<double, 6> o{};
    for (std::size_t i = 0; i < 6; ++i) o[i] = wcsOffsets_[static_cast<std::size_t>(wcs_)][i] + g92_[i];
    return o;
}

AxisVector SimGrbl::workOffset() const
{
    const auto o = activeOffset();
    AxisVector v;
    for (int i = 0; i < nAxes_; ++i) v[v.count++] = o[static_cast<std::size_t>(i)];
    return v;
}

std::string SimGrbl::formatAxes(const std::array<double, 6>& v) const
{
    std::string s;
    for (int i = 0; i < nAxes_; ++i) {
        if (i) s += ',';
        s += fmt3(v[static_cast<std::size_t>(i)]);
    }
    return s;
}

void SimGrbl::reconnect()
{
    connected_ = true;
    rx_.clear();
    out_.clear();
    softReset();
}

void SimGrbl::write(std::string_view bytes)
{
    if (!connected_) throw TransportError(describe() + ": link down (write)");
    for (const char ch : bytes) {
        const auto c = static_cast<unsigned char>(ch);
        if (c == '?' || c == '!' || c == '~' || c == 0x18 || c >= 0x80) {
            realtime(c);
            continue;
        }
        if (rx_.size() >= static_cast<std::size_t>(config_.rxBufferSize)) {
            ++overflowBytes_;
            violations_.push_back("RX buffer overflow: byte " + std::to_string(c) + " dropped with " +
                                  std::to_string(rx_.size()) + " bytes buffered after line " +
                                  std::to_string(received_.size()));
            continue;
        }
        rx_.push_back(ch);
        maxRxFill_ = std::max(maxRxFill_, rx_.size());
    }
}

std::size_t SimGrbl::read(char* buf, std::size_t n, std::chrono::milliseconds timeout)
{
    if (!connected_) throw TransportError(describe() + ": link down (read)");
    processInput();
    if (out_.empty() && connected_) {
        advance(timeout);
        processInput();
    }
    if (!connected_) throw TransportError(describe() + ": link down (read)");
    const std::size_t k = std::min(n, out_.size());
    std::memcpy(buf, out_.data(), k);
    out_.erase(0, k);
    return k;
}

void SimGrbl::advance(std::chrono::steady_clock::duration dt)
{
    if (dt.count() < 0) return;
    time_ += dt;
    if (config_.alarmAt && !alarmFired_ && time_ >= *config_.alarmAt) {
        alarmFired_ = true;
        raiseAlarm(config_.alarmCode, config_.alarmCode == 1 || config_.alarmCode == 2 || config_.alarmCode == 3);
        return;
    }
    const bool moving = state_ == MachineState::Run || state_ == MachineState::Jog || state_ == MachineState::Idle ||
                        state_ == MachineState::Check;
    if (!moving) return;
    double wall = std::chrono::duration<double>(dt).count() * config_.speedup;
    while (!blocks_.empty()) {
        Block& b = blocks_.front();
        if (b.pause) { // M0 reached: hold until cycle start
            blocks_.pop_front();
            state_ = MachineState::Hold;
            subState_ = 0;
            return;
        }
        if (wall <= 0) break;
        const double factor = (b.rapid ? ovRapid_ : ovFeed_) / 100.0;
        const double left = b.duration - b.done;
        const double take = std::min(left, wall * factor);
        b.done += take;
        wall -= take / factor;
        if (b.done >= b.duration - 1e-12) {
            pos_ = b.end;
            blocks_.pop_front();
        } else {
            const double f = b.duration > 0 ? b.done / b.duration : 1.0;
            for (std::size_t i = 0; i < 6; ++i) pos_[i] = b.start[i] + f * (b.end[i] - b.start[i]);
        }
    }
    if (state_ != MachineState::Check) {
        if (blocks_.empty())
            state_ = MachineState::Idle;
        else
            state_ = blocks_.front().jog ? MachineState::Jog : MachineState::Run;
    }
}

void SimGrbl::injectAlarm(int code)
{
    raiseAlarm(code, code == 1 || code == 2 || code == 3);
}

void SimGrbl::realtime(unsigned char c)
{
    realtime_.push_back(static_cast<char>(c));
    // GRBL 1.1 report.c: an override or accessory change puts Ov (and A) into the very next
    // status report instead of waiting for the refresh count.
    if (c >= 0x90 && c <= 0xA1) ovReportNow_ = true;
    switch (c) {
    case '?':
        statusReport();
        return;
    case '!':
        if (state_ == MachineState::Run) {
            state_ = MachineState::Hold;
            subState_ = 0; // no acceleration modelled: the hold completes at once
        } else if (state_ == MachineState::Jog) {
            blocks_.clear(); // a hold cancels a jog
            planned_ = pos_;
            state_ = MachineState::Idle;
        }
        return;
    case '~':
        if (state_ == MachineState::Hold || state_ == MachineState::Door) {
            subState_ = -1;
            state_ = blocks_.empty() ? MachineState::Idle : MachineState::Run;
        }
        return;
    case 0x18:
        softReset();
        return;
    case 0x84:
        if (state_ == MachineState::Run || state_ == MachineState::Idle || state_ == MachineState::Hold) {
            state_ = MachineState::Door;
            subState_ = 0; // the door is taken as closed again at once: ready to resume
        }
        return;
    case 0x85:
        if (state_ == MachineState::Jog) {
            blocks_.clear();
            planned_ = pos_;
            state_ = MachineState::Idle;
        }
        return;
    case 0x90:
        ovFeed_ = 100;
        return;
    case 0x91:
        ovFeed_ = std::min(200, ovFeed_ + 10);
        return;
    case 0x92:
        ovFeed_ = std::max(10, ovFeed_ - 10);
        return;
    case 0x93:
        ovFeed_ = std::min(200, ovFeed_ + 1);
        return;
    case 0x94:
        ovFeed_ = std::max(10, ovFeed_ - 1);
        return;
    case 0x95:
        ovRapid_ = 100;
        return;
    case 0x96:
        ovRapid_ = 50;
        return;
    case 0x97:
        ovRapid_ = 25;
        return;
    case 0x99:
        ovSpindle_ = 100;
        return;
    case 0x9A:
        ovSpindle_ = std::min(200, ovSpindle_ + 10);
        return;
    case 0x9B:
        ovSpindle_ = std::max(10, ovSpindle_ - 10);
        return;
    case 0x9C:
        ovSpindle_ = std::min(200, ovSpindle_ + 1);
        return;
    case 0x9D:
        ovSpindle_ = std::max(10, ovSpindle_ - 1);
        return;
    case 0xA0:
        flood_ = !flood_;
        return;
    case 0xA1:
        mist_ = !mist_;
        return;
    default:
        return; // other extended bytes are ignored, like GRBL does
    }
}

void SimGrbl::softReset()
{
    const bool moving = (state_ == MachineState::Run || state_ == MachineState::Jog) && !blocks_.empty();
    rx_.clear();
    blocks_.clear();
    planned_ = pos_;
    needsReset_ = false;
    checkMode_ = false;
    subState_ = -1;
    motion_ = 0;
    absolute_ = true;
    inches_ = false;
    inverseTime_ = false;
    plane_ = 17;
    wcs_ = 0;
    feed_ = 0;
    spindle_ = 5;
    spindleSpeed_ = 0;
    flood_ = mist_ = false;
    g92_ = {};
    ovFeed_ = ovRapid_ = ovSpindle_ = 100;
    if (moving) {
        // GRBL cannot vouch for the position after an abort during motion.
        output("ALARM:3");
        state_ = MachineState::Alarm;
    } else if (state_ != MachineState::Alarm) {
        state_ = MachineState::Idle;
    }
    banner();
}

void SimGrbl::raiseAlarm(int code, bool needsReset)
{
    blocks_.clear();
    planned_ = pos_;
    rx_.clear();
    state_ = MachineState::Alarm;
    subState_ = -1;
    needsReset_ = needsReset;
    output("ALARM:" + std::to_string(code));
    if (needsReset) output("[MSG:Reset to continue]");
}

void SimGrbl::statusReport()
{
    std::string s = "<";
    s += machineStateName(state_);
    if ((state_ == MachineState::Hold || state_ == MachineState::Door) && subState_ >= 0)
        s += ":" + std::to_string(subState_);
    const auto off = activeOffset();
    if (config_.reportWorkPosition) {
        std::array<double, 6> w{};
        for (std::size_t i = 0; i < 6; ++i) w[i] = pos_[i] - off[i];
        s += "|WPos:" + formatAxes(w);
    } else {
        s += "|MPos:" + formatAxes(pos_);
    }
    const int freeBlocks = config_.plannerBlocks - static_cast<int>(blocks_.size());
    s +=
        "|Bf:" + std::to_string(freeBlocks) + "," + std::to_string(config_.rxBufferSize - static_cast<int>(rx_.size()));
    if (!blocks_.empty() && blocks_.front().lineNumber >= 0) s += "|Ln:" + std::to_string(blocks_.front().lineNumber);
    const double feedNow = blocks_.empty() || state_ == MachineState::Hold ? 0.0 : blocks_.front().feed;
    s += "|FS:" + fmt0(feedNow) + "," + fmt0(spindle_ == 5 ? 0.0 : spindleSpeed_);
    const std::uint64_t k = reportCount_++;
    const std::uint64_t every = static_cast<std::uint64_t>(std::max(1, config_.wcoEvery));
    if (k % every == 0) s += "|WCO:" + formatAxes(off);
    if (k % every == 1 % every || ovReportNow_) {
        ovReportNow_ = false;
        s += "|Ov:" + std::to_string(ovFeed_) + "," + std::to_string(ovRapid_) + "," + std::to_string(ovSpindle_);
        std::string a;
        if (spindle_ == 3) a += 'S';
        if (spindle_ == 4) a += 'C';
        if (flood_) a += 'F';
        if (mist_) a += 'M';
        if (!a.empty()) s += "|A:" + a;
    }
    if (config_.grblHal) s += "|WCS:G" + std::to_string(54 + wcs_);
    s += ">";
    output(s);
}

void SimGrbl::pushSpam()
{
    output("[MSG:spam " + std::to_string(received_.size()) + "]");
    statusReport();
    output("[GC:G" + std::to_string(motion_) + " G" + std::to_string(54 + wcs_) + " G17 G21 G90 G94 M5 M9 T0 F0 S0]");
    output("$10=1");
    output(">G54:ok");
    output("[echo:G54]");
}

void SimGrbl::processInput()
{
    int parsed = 0;
    while (connected_ && (config_.maxLinesPerRead <= 0 || parsed < config_.maxLinesPerRead)) {
        if (needsReset_) {
            rx_.clear(); // GRBL ignores serial input until reset after a critical alarm
            return;
        }
        const std::size_t end = rx_.find_first_of("\r\n");
        if (end == std::string::npos) return;
        std::string line = rx_.substr(0, end);
        // A motion line waits in the RX buffer while the planner is full.
        const bool system = !line.empty() && line.front() == '$' && line.rfind("$J=", 0) != 0;
        if (!system && plannerFull() && !checkMode_) return;
        rx_.erase(0, end + 1);
        if (line.empty()) continue; // the '\n' of a "\r\n", or a blank line: GRBL ignores it
        ++parsed;
        received_.push_back(line);
        executeLine(line);
        const int n = static_cast<int>(received_.size());
        if (config_.spamPushMessages) pushSpam();
        if (config_.garbageEvery > 0 && n % config_.garbageEvery == 0) output("\x07~#garbage<|]ok?");
        if (config_.disconnectAfterLines > 0 && !disconnectFired_ && n >= config_.disconnectAfterLines) {
            disconnectFired_ = true;
            connected_ = false;
            out_.clear();
        }
    }
}

void SimGrbl::executeLine(const std::string& raw)
{
    // GRBL's own line cleaning: drop blanks and comments, upper-case.
    std::string line;
    bool comment = false;
    for (const char c : raw) {
        if (comment) {
            if (c == ')') comment = false;
            continue;
        }
        if (c == '(') {
            comment = true;
            continue;
        }
        if (c == ';') break;
        if (static_cast<unsigned char>(c) <= ' ') continue;
        line.push_back(c >= 'a' && c <= 'z' ? static_cast<char>(c - 'a' + 'A') : c);
    }
    int status = kOk;
    if (static_cast<int>(raw.size()) + 1 > config_.maxLineLength)
        status = 11;
    else if (config_.errorOnLine > 0 && static_cast<int>(received_.size()) == config_.errorOnLine)
        status = config_.errorCode;
    else if (line.empty())
        status = kOk;
    else if (line.front() == '$')
        status = systemCommand(line);
    else if (state_ == MachineState::Alarm || state_ == MachineState::Jog)
        status = 9;
    else
        status = executeGcode(line, false);
    if (status < 0) return; // already answered ($C off) or an alarm replaced the reply
    output(status == kOk ? "ok" : "error:" + std::to_string(status));
}

int SimGrbl::systemCommand(const std::string& line)
{
    const bool idleOrAlarm = state_ == MachineState::Idle || state_ == MachineState::Alarm;
    if (line == "$") {
        output("[HLP:$$ $# $G $I $N $x=val $Nx=line $J=line $SLP $C $X $H ~ ! ? ctrl-x]");
        return kOk;
    }
    if (line.rfind("$J=", 0) == 0) {
        if (state_ != MachineState::Idle && state_ != MachineState::Jog) return 8;
        return executeGcode(line.substr(3), true);
    }
    if (line == "$G") {
        std::string s = "[GC:G" + std::to_string(motion_) + " G" + std::to_string(54 + wcs_) + " G" +
                        std::to_string(plane_) + (inches_ ? " G20" : " G21") + (absolute_ ? " G90" : " G91") +
                        (inverseTime_ ? " G93" : " G94") + " M" + std::to_string(spindle_) + (flood_ ? " M8" : "") +
                        (mist_ ? " M7" : "") + (!flood_ && !mist_ ? " M9" : "") + " T" + std::to_string(tool_) + " F" +
                        fmt0(feed_) + " S" + fmt0(spindleSpeed_) + "]";
        output(s);
        return kOk;
    }
    if (line == "$I") {
        if (config_.grblHal) {
            output("[VER:1.1f.20230610:]");
            output("[OPT:VNMSL," + std::to_string(config_.plannerBlocks) + "," + std::to_string(config_.rxBufferSize) +
                   "," + std::to_string(nAxes_) + ",0]");
            output("[AXS:" + std::to_string(nAxes_) + ":" + config_.axes.substr(0, static_cast<std::size_t>(nAxes_)) +
                   "]");
            output("[FIRMWARE:grblHAL]");
        } else {
            output("[VER:1.1h.20190830:]");
            output("[OPT:V," + std::to_string(config_.plannerBlocks) + "," + std::to_string(config_.rxBufferSize) +
                   "]");
        }
        return kOk;
    }
    if (line == "$$") {
        if (!idleOrAlarm) return 8;
        for (const auto& [k, v] : settings_) output("$" + std::to_string(k) + "=" + v);
        return kOk;
    }
    if (line == "$#") {
        for (int i = 0; i < 6; ++i)
            output("[G" + std::to_string(54 + i) + ":" + formatAxes(wcsOffsets_[static_cast<std::size_t>(i)]) + "]");
        output("[G28:" + formatAxes(g28_) + "]");
        output("[G30:" + formatAxes(g30_) + "]");
        output("[G92:" + formatAxes(g92_) + "]");
        output("[TLO:0.000]");
        output("[PRB:" + formatAxes({}) + ":0]");
        return kOk;
    }
    if (line == "$N") {
        output("$N0=");
        output("$N1=");
        return kOk;
    }
    if (line == "$X") {
        if (state_ == MachineState::Alarm) {
            state_ = MachineState::Idle;
            output("[MSG:Caution: Unlocked]");
        }
        return kOk;
    }
    if (line == "$H") {
        if (!idleOrAlarm) return 8;
        // Homing: every axis ends at machine zero (GRBL with $23=0 homes to the positive end
        // and calls it zero).
        blocks_.clear();
        pos_ = {};
        planned_ = {};
        state_ = MachineState::Idle;
        return kOk;
    }
    if (line == "$C") {
        if (checkMode_) {
            output("[MSG:Disabled]");
            output("ok");
            softReset();
            return -1;
        }
        if (state_ != MachineState::Idle) return 8;
        checkMode_ = true;
        state_ = MachineState::Check;
        output("[MSG:Enabled]");
        return kOk;
    }
    if (line == "$SLP") {
        blocks_.clear();
        state_ = MachineState::Sleep;
        output("[MSG:Sleeping]");
        return kOk;
    }
    if (line == "$RST=$" || line == "$RST=#" || line == "$RST=*") {
        if (!idleOrAlarm) return 8;
        if (line != "$RST=$") {
            wcsOffsets_ = {};
            g28_ = g30_ = {};
        }
        return kOk;
    }
    if (line.rfind("$N", 0) == 0 && line.find('=') != std::string::npos) return idleOrAlarm ? kOk : 8;
    const std::size_t eq = line.find('=');
    if (eq != std::string::npos && eq > 1) {
        int key = 0;
        const auto r = std::from_chars(line.data() + 1, line.data() + eq, key);
        if (r.ec != std::errc() || r.ptr != line.data() + eq) return 3;
        double v = 0;
        const auto rv = std::from_chars(line.data() + eq + 1, line.data() + line.size(), v);
        if (rv.ec != std::errc() || rv.ptr != line.data() + line.size()) return 2;
        if (!settings_.count(key)) return 3;
        if (!idleOrAlarm) return 8;
        if (v < 0) return 4;
        settings_[key] = line.substr(eq + 1);
        return kOk;
    }
    return 3;
}

int SimGrbl::executeGcode(const std::string& line, bool jog)
{
    // --- words ---
    std::vector<Word> words;
    std::size_t i = 0;
    while (i < line.size()) {
        const char letter = line[i];
        if (letter < 'A' || letter > 'Z') return 1;
        ++i;
        std::size_t j = i;
        if (j < line.size() && (line[j] == '-' || line[j] == '+')) ++j;
        while (j < line.size() && ((line[j] >= '0' && line[j] <= '9') || line[j] == '.')) ++j;
        double v = 0;
        const char* b = line.data() + i + (i < line.size() && line[i] == '+' ? 1 : 0);
        const auto r = std::from_chars(b, line.data() + j, v);
        if (j == i || r.ec != std::errc() || r.ptr != line.data() + j) return 2;
        words.push_back({letter, v});
        i = j;
    }

    // --- decode ---
    std::optional<int> motion;   // 0..3, 80
    std::optional<int> nonModal; // 4, 10, 28, 30, 53(*), 92
    double nonModalValue = 0;
    bool g53 = false;
    std::array<std::optional<double>, 6> axis{};
    std::optional<double> f, s, p, l, n;
    int t = -1;
    std::vector<int> mcodes;
    std::string seen;
    int newUnits = -1, newDistance = -1, newWcs = -1, newPlane = -1, newFeedMode = -1;
    for (const Word& w : words) {
        if (w.letter == 'G') {
            const double g = w.value;
            const int gi = static_cast<int>(std::lround(g));
            const bool integral = near(g, gi);
            if (integral && (gi == 0 || gi == 1 || gi == 2 || gi == 3 || gi == 80)) {
                if (motion) return 21;
                motion = gi;
            } else if (integral && (gi == 4 || gi == 10 || gi == 28 || gi == 30 || gi == 92)) {
                if (nonModal) return 21;
                nonModal = gi;
                nonModalValue = g;
            } else if (near(g, 28.1) || near(g, 30.1) || near(g, 92.1)) {
                if (nonModal) return 21;
                nonModal = static_cast<int>(g);
                nonModalValue = g;
            } else if (integral && gi == 53) {
                g53 = true;
            } else if (integral && (gi == 17 || gi == 18 || gi == 19)) {
                newPlane = gi;
            } else if (integral && (gi == 20 || gi == 21)) {
                newUnits = gi;
            } else if (integral && (gi == 90 || gi == 91)) {
                newDistance = gi;
            } else if (near(g, 91.1)) {
                // Arc IJK distance incremental: GRBL's only (and default) arc mode; G90.1
                // is not supported (error:20, below).
            } else if (integral && (gi == 93 || gi == 94)) {
                newFeedMode = gi;
            } else if (integral && gi >= 54 && gi <= 59) {
                newWcs = gi - 54;
            } else {
                return 20; // G38.2, G59.1, G43.1, G5, ...: not supported here
            }
            continue;
        }
        if (w.letter == 'M') {
            const int mi = static_cast<int>(std::lround(w.value));
            if (!near(w.value, mi)) return 23;
            if (mi != 0 && mi != 1 && mi != 2 && mi != 30 && mi != 3 && mi != 4 && mi != 5 && mi != 7 && mi != 8 &&
                mi != 9)
                return 20;
            mcodes.push_back(mi);
            continue;
        }
        if (seen.find(w.letter) != std::string::npos) return 25;
        seen.push_back(w.letter);
        const std::size_t ax = config_.axes.find(w.letter);
        if (ax != std::string::npos && static_cast<int>(ax) < nAxes_) {
            axis[ax] = w.value;
            continue;
        }
        switch (w.letter) {
        case 'F':
            f = w.value;
            break;
        case 'S':
            s = w.value;
            break;
        case 'P':
            p = w.value;
            break;
        case 'L':
            l = w.value;
            break;
        case 'N':
            n = w.value;
            break;
        case 'T':
            t = static_cast<int>(w.value);
            break;
        case 'I':
        case 'J':
        case 'K':
        case 'R':
            break; // arc words: arcs run straight to their end point
        default:
            return 20;
        }
    }
    bool anyAxis = false;
    for (const auto& a : axis) anyAxis = anyAxis || a.has_value();
    if (jog) {
        if (!f || motion || nonModal || !mcodes.empty() || !anyAxis) return 16;
    }
    if (f && *f < 0) return 4;
    if (s && *s < 0) return 4;

    // --- modal updates in RS274/NGC order ---
    if (!jog) {
        if (f) feed_ = *f;
        if (s) spindleSpeed_ = *s;
        if (t >= 0) tool_ = t;
        for (const int m : mcodes) {
            if (m == 3 || m == 4 || m == 5) spindle_ = m;
            if (m == 7) mist_ = true;
            if (m == 8) flood_ = true;
            if (m == 9) flood_ = mist_ = false;
            if (m == 2 || m == 30) {
                spindle_ = 5;
                flood_ = mist_ = false;
                motion_ = 1;
                absolute_ = true;
                wcs_ = 0;
            }
        }
        if (newPlane > 0) plane_ = newPlane;
        if (newUnits > 0) inches_ = newUnits == 20;
        if (newWcs >= 0) wcs_ = newWcs;
        if (newDistance > 0) absolute_ = newDistance == 90;
        if (newFeedMode > 0) inverseTime_ = newFeedMode == 93;
    }
    const bool jogInches = jog ? (newUnits > 0 ? newUnits == 20 : inches_) : inches_;
    const bool jogAbsolute = jog ? (newDistance > 0 ? newDistance == 90 : absolute_) : absolute_;
    const double unit = jogInches ? 25.4 : 1.0;
    const auto linearScale = [&](std::size_t ax) { return ax < 3 ? unit : 1.0; }; // A/B/C in degrees
    const auto off = activeOffset();

    if (nonModal && *nonModal == 10) {
        if (!l || !p) return 28;
        const int li = static_cast<int>(std::lround(*l));
        int pi = static_cast<int>(std::lround(*p));
        if (li != 2 && li != 20) return 20;
        if (pi < 0 || pi > 6) return 29;
        const std::size_t sys = static_cast<std::size_t>(pi == 0 ? wcs_ : pi - 1);
        if (!anyAxis) return 26;
        for (std::size_t a = 0; a < 6; ++a) {
            if (!axis[a]) continue;
            const double v = *axis[a] * linearScale(a);
            // L2: the offset itself; L20: the offset that makes the current position read v.
            wcsOffsets_[sys][a] = li == 2 ? v : planned_[a] - g92_[a] - v;
        }
        return kOk;
    }
    if (nonModal && *nonModal == 92) {
        if (near(nonModalValue, 92.1)) {
            g92_ = {};
            return kOk;
        }
        if (!anyAxis) return 26;
        for (std::size_t a = 0; a < 6; ++a)
            if (axis[a])
                g92_[a] = planned_[a] - wcsOffsets_[static_cast<std::size_t>(wcs_)][a] - *axis[a] * linearScale(a);
        return kOk;
    }
    if (nonModal && (near(nonModalValue, 28.1) || near(nonModalValue, 30.1))) {
        (near(nonModalValue, 28.1) ? g28_ : g30_) = planned_;
        return kOk;
    }

    const auto plan = [&](const std::array<double, 6>& target, bool rapid, double rate, double duration) {
        Block b;
        b.start = planned_;
        b.end = target;
        b.rapid = rapid;
        b.jog = jog;
        b.feed = rate;
        b.lineNumber = n ? static_cast<std::int64_t>(*n) : -1;
        double d2 = 0;
        for (std::size_t a = 0; a < 6; ++a) d2 += (target[a] - planned_[a]) * (target[a] - planned_[a]);
        b.duration = duration >= 0 ? duration : (rate > 0 ? std::sqrt(d2) / rate * 60.0 : 0.0);
        if (config_.softLimits) {
            for (int a = 0; a < nAxes_; ++a) {
                const std::size_t k = static_cast<std::size_t>(a);
                if (target[k] < config_.travelMin[k] - 1e-9 || target[k] > config_.travelMax[k] + 1e-9) {
                    if (jog) return 15;
                    raiseAlarm(2, true);
                    return -2;
                }
            }
        }
        planned_ = target;
        if (checkMode_) return kOk;
        if (d2 == 0 && duration <= 0) return kOk;
        blocks_.push_back(b);
        if (state_ == MachineState::Idle) state_ = jog ? MachineState::Jog : MachineState::Run;
        return kOk;
    };

    if (nonModal && *nonModal == 4) {
        if (!p || *p < 0) return 28;
        return plan(planned_, false, 0, *p);
    }
    if (nonModal && (*nonModal == 28 || *nonModal == 30)) {
        // Optional intermediate point, then the stored position, both at rapid rate.
        std::array<double, 6> mid = planned_;
        for (std::size_t a = 0; a < 6; ++a)
            if (axis[a])
                mid[a] = jogAbsolute ? *axis[a] * linearScale(a) + off[a] : planned_[a] + *axis[a] * linearScale(a);
        int st = plan(mid, true, config_.rapidRate, -1);
        if (st != kOk) return st;
        return plan(*nonModal == 28 ? g28_ : g30_, true, config_.rapidRate, -1);
    }

    const auto move = [&]() -> int {
        int mode = jog ? 1 : (motion ? *motion : motion_);
        if (!jog && motion) motion_ = *motion;
        if (!anyAxis) return kOk; // "G1 F1200": sets the mode, moves nothing (GRBL accepts it)
        if (mode == 80) return 31;
        if (g53 && mode != 0 && mode != 1) return 30;
        std::array<double, 6> target = planned_;
        for (std::size_t a = 0; a < 6; ++a) {
            if (!axis[a]) continue;
            const double v = *axis[a] * linearScale(a);
            if (g53)
                target[a] = v;
            else
                target[a] = jogAbsolute ? v + off[a] : planned_[a] + v;
        }
        if (mode == 0) return plan(target, true, config_.rapidRate, -1);
        double rate = jog ? *f * unit : feed_ * unit;
        if (!jog && inverseTime_) {
            if (!f) return 22;
            return plan(target, false, 0, 60.0 / *f);
        }
        if (rate <= 0) return 22;
        return plan(target, false, rate, -1);
    };
    const int result = move();
    // M0 (program pause) takes effect after the block's motion, once the planner has run
    // everything before it: GRBL then holds (Hold:0) until a cycle start. Check mode and
    // M1 (optional stop, off in GRBL's default build) do not pause.
    const bool programPause = std::find(mcodes.begin(), mcodes.end(), 0) != mcodes.end();
    if (result == kOk && !jog && programPause && !checkMode_) {
        Block b;
        b.start = b.end = planned_;
        b.pause = true;
        b.lineNumber = n ? static_cast<std::int64_t>(*n) : -1;
        blocks_.push_back(b);
        if (state_ == MachineState::Idle) state_ = MachineState::Run;
    }
    return result;
}

} // namespace fresa::machine
