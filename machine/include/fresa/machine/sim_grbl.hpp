// Fresa — a simulated GRBL 1.1 / grblHAL controller, in process, for tests and demos.
//
// SPDX-License-Identifier: GPL-3.0-or-later
//
// SimGrbl implements Transport: write() is the controller's serial input, read() returns
// what it printed. It keeps its own simulated clock (now()): time advances only inside
// read() when no output is waiting (by the read timeout) or through advance(), so a run
// driven by a GrblStreamer using now() as its clock is reproducible bit for bit.
//
// What it models, the way GRBL 1.1 does it:
// - a serial RX buffer of rxBufferSize bytes that it ENFORCES: a byte arriving while the
//   buffer is full is dropped and counted as an overflow (real GRBL corrupts the line);
//   real-time bytes are picked out before the buffer and never take space in it;
// - a line parser for G0/G1 (G2/G3 move straight to their end point), G4, G10 L2/L20,
//   G17-G19, G20/G21, G28/G30 (+ .1), G53, G54-G59, G80, G90/G91, G91.1, G92/G92.1, G93/G94,
//   M0-M9 (M0 pauses: Hold:0 until cycle start), M30, F S T N P L I J K R, axis words of
//   the configured axes (XYZA by default),
//   answering ok or error:N (1 expected letter, 2 bad number, 20 unsupported, 21 modal
//   group, 22 no feed, 25 repeated word, ...);
// - a planner of plannerBlocks blocks that executes each move in simulated time
//   distance / feed (mm/min; the A axis counts its degrees as mm like GRBL's planner does),
//   scaled by the feed/rapid overrides and a speed-up factor; a line waits in the RX buffer
//   (unacknowledged) while the planner is full;
// - status reports for '?' with MPos (or WPos), Bf, Ln, FS, Pn, WCO every wcoEvery-th
//   report, Ov and A; feed hold '!', cycle start '~', soft reset 0x18 (banner; ALARM:3
//   when reset during motion), safety door 0x84, jog cancel 0x85, overrides 0x90..0xA1;
// - $ commands: $, $$, $N=V, $#, $G, $I (with [AXS:] in grblHAL mode), $N, $X, $H, $C,
//   $J=, $SLP, $RST=; alarms with "[MSG:Reset to continue]"; check mode; soft limits.
//
// Faults on request: error:N on the M-th received line, an alarm at a simulated time, a
// dropped link after N received lines (read() and write() then throw TransportError),
// push-message spam and garbage lines between replies, a cap on lines parsed per read().
#pragma once

#include "fresa/machine/grbl_messages.hpp"
#include "fresa/machine/transport.hpp"

#include <array>
#include <chrono>
#include <cstdint>
#include <deque>
#include <map>
#include <optional>
#include <string>
#include <vector>

namespace fresa::machine {

struct SimGrblConfig {
    bool grblHal = false;            ///< banner, $I and code numbering of grblHAL instead of GRBL 1.1h
    int rxBufferSize = 128;          ///< serial RX buffer, bytes (GRBL 128; use 1024 for grblHAL)
    int plannerBlocks = 15;          ///< planner size (GRBL 15 on an Uno, grblHAL 35 or more)
    int maxLineLength = 80;          ///< line buffer incl. terminator: longer lines get error:11 (grblHAL 256)
    std::string axes = "XYZA";       ///< axis letters, 3..6 of XYZABC, in report order
    double rapidRate = 5000.0;       ///< G0 rate, mm/min (deg/min for A)
    double speedup = 1.0;            ///< simulated motion runs this many times faster
    int maxLinesPerRead = 0;         ///< 0 = unlimited; else lines parsed per read() (slow acks)
    int wcoEvery = 10;               ///< WCO in every wcoEvery-th status report (first one included)
    bool reportWorkPosition = false; ///< $10: report WPos instead of MPos
    bool spamPushMessages = false;   ///< after every line: [MSG:], <status>, [GC:], $10=, >G54:ok pushes
    int garbageEvery = 0;            ///< 0 = off; else a garbage line after every N-th received line
    bool softLimits = false;         ///< targets outside [travelMin, travelMax] raise ALARM:2
    std::array<double, 6> travelMin{-400, -300, -100, -1e9, -1e9, -1e9}; ///< mm / deg, machine coordinates
    std::array<double, 6> travelMax{0, 0, 0, 1e9, 1e9, 1e9};
    // --- fault injection ---
    int errorOnLine = 0; ///< 0 = off; else the M-th received line (1-based) gets error:errorCode
    int errorCode = 20;
    std::optional<std::chrono::milliseconds> alarmAt; ///< raise ALARM:alarmCode at this simulated time
    int alarmCode = 1;
    int disconnectAfterLines = 0; ///< 0 = off; else the link drops right after the N-th received line
};

class SimGrbl : public Transport {
public:
    explicit SimGrbl(SimGrblConfig config = {});

    void write(std::string_view bytes) override;
    std::size_t read(char* buf, std::size_t n, std::chrono::milliseconds timeout) override;
    std::string describe() const override;

    /// The simulated clock: time_point{} plus the simulated time elapsed.
    std::chrono::steady_clock::time_point now() const { return std::chrono::steady_clock::time_point{} + time_; }
    /// Lets simulated time pass (motion executes, alarms fire).
    void advance(std::chrono::steady_clock::duration dt);

    /// Every line taken from the RX buffer, in order, as received (terminator removed).
    const std::vector<std::string>& receivedLines() const { return received_; }
    /// Bytes dropped because the RX buffer was full.
    std::size_t overflowBytes() const { return overflowBytes_; }
    /// The largest RX buffer fill seen, bytes.
    std::size_t maxRxFill() const { return maxRxFill_; }
    /// Human descriptions of protocol violations seen (overflows), in order.
    const std::vector<std::string>& violations() const { return violations_; }
    /// Machine position, mm / deg, one value per configured axis.
    AxisVector position() const;
    /// The active work coordinate offset (G54..G59 plus G92), mm / deg.
    AxisVector workOffset() const;
    MachineState state() const { return state_; }
    bool connected() const { return connected_; }
    /// Real-time bytes received, in order.
    const std::string& realtimeReceived() const { return realtime_; }
    int feedOverride() const { return ovFeed_; }
    /// Raises ALARM:code now, as a limit switch or an e-stop would mid-job (codes 1, 2 and 3
    /// also lose the position and need $X or homing).
    void injectAlarm(int code);
    /// Lets the link come back (after a disconnectAfterLines fault) as after a replug:
    /// the controller was reset (banner), the fault does not fire again.
    void reconnect();

private:
    struct Block {
        std::array<double, 6> start{}, end{};
        double duration = 0; // simulated seconds at 100 % override
        double done = 0;
        double feed = 0; // mm/min for FS
        bool rapid = false;
        bool jog = false;
        bool pause = false; // M0: hold when it reaches the front
        std::int64_t lineNumber = -1;
    };

    void output(const std::string& line);
    void realtime(unsigned char c);
    void processInput();
    void executeLine(const std::string& raw);
    int executeGcode(const std::string& line, bool jog);
    int systemCommand(const std::string& line);
    void softReset();
    void raiseAlarm(int code, bool needsReset);
    void statusReport();
    void pushSpam();
    bool plannerFull() const { return static_cast<int>(blocks_.size()) >= config_.plannerBlocks; }
    std::array<double, 6> activeOffset() const;
    std::string formatAxes(const std::array<double, 6>& v) const;
    void banner();

    SimGrblConfig config_;
    int nAxes_ = 4;
    std::chrono::steady_clock::duration time_{};
    bool connected_ = true;
    bool disconnectFired_ = false;
    bool alarmFired_ = false;

    std::string rx_;
    std::string out_;
    std::string realtime_;
    std::vector<std::string> received_;
    std::vector<std::string> violations_;
    std::size_t overflowBytes_ = 0;
    std::size_t maxRxFill_ = 0;

    MachineState state_ = MachineState::Idle;
    int subState_ = -1;
    bool needsReset_ = false;
    bool checkMode_ = false;
    std::deque<Block> blocks_;
    std::array<double, 6> pos_{};     // machine position now
    std::array<double, 6> planned_{}; // machine position after the last planned block

    // Parser modal state.
    int motion_ = 0; // 0,1,2,3, 80
    bool absolute_ = true;
    bool inches_ = false;
    bool inverseTime_ = false;
    int plane_ = 17;
    int wcs_ = 0; // 0..5 = G54..G59
    double feed_ = 0;
    double spindleSpeed_ = 0;
    int spindle_ = 5; // 3, 4, 5
    bool flood_ = false, mist_ = false;
    int tool_ = 0;
    std::array<std::array<double, 6>, 6> wcsOffsets_{};
    std::array<double, 6> g92_{};
    std::array<double, 6> g28_{}, g30_{};
    std::map<int, std::string> settings_;

    int ovFeed_ = 100, ovRapid_ = 100, ovSpindle_ = 100;
    bool ovReportNow_ = false; // an override changed: Ov goes into the next report
    std::uint64_t reportCount_ = 0;
};

} // namespace fresa::machine
