// SPDX-License-Identifier: GPL-3.0-or-later
#include "fresa/machine/grbl_streamer.hpp"
#include "fresa/machine/sim_grbl.hpp"

#include <gtest/gtest.h>

#include <string>
#include <vector>

using namespace fresa::machine;
using namespace std::chrono_literals;

namespace {

// A 4-axis program with comments and blank lines between the moves.
std::string makeProgram(int moves, bool decorate = true)
{
    std::string s = "%\n(fresa test job)\nG21 G90 G94\nG1 F1200\n";
    for (int i = 0; i < moves; ++i) {
        if (decorate && i % 7 == 0) s += "\n";
        if (decorate && i % 11 == 0) s += "(comment " + std::to_string(i) + ")\n";
        s += "G1 X" + std::to_string(i % 50) + ".5 Y" + std::to_string((i * 7) % 40) + " Z-" + std::to_string(i % 3) +
             " A" + std::to_string((i * 13) % 360) + (decorate ? " ; move\n" : "\n");
    }
    s += "M5\n";
    return s;
}

std::vector<std::string> texts(const std::vector<StreamLine>& lines)
{
    std::vector<std::string> t;
    for (const auto& l : lines) t.push_back(l.text);
    return t;
}

struct Rig {
    SimGrbl sim;
    GrblStreamer streamer;
    std::vector<LogEvent> log;
    Rig(SimGrblConfig c, StreamerParams p) : sim(std::move(c)), streamer(sim, p, [this] { return sim.now(); })
    {
        streamer.setLogCallback([this](const LogEvent& e) { log.push_back(e); });
        EXPECT_TRUE(streamer.awaitWelcome());
    }
};

SimGrblConfig fastSim()
{
    SimGrblConfig c;
    c.speedup = 50.0;
    return c;
}

} // namespace

TEST(GrblStreamer, StreamsEveryLineOnceInOrderWithoutOverflow)
{
    const auto program = prepareProgram(makeProgram(2000));
    for (const int rx : {128, 64}) {
        SimGrblConfig c = fastSim();
        c.rxBufferSize = rx;
        StreamerParams p;
        p.rxBufferSize = rx;
        Rig rig(c, p);
        rig.streamer.startJob(program);
        EXPECT_EQ(rig.streamer.runToCompletion(std::chrono::hours(10)), StreamState::Finished)
            << rig.streamer.stats().message;
        EXPECT_EQ(rig.sim.receivedLines(), texts(program)) << "rx " << rx;
        EXPECT_EQ(rig.sim.overflowBytes(), 0u) << (rig.sim.violations().empty() ? "" : rig.sim.violations()[0]);
        const auto& st = rig.streamer.stats();
        EXPECT_EQ(st.sent, program.size());
        EXPECT_EQ(st.acknowledged, program.size());
        EXPECT_EQ(st.unexpectedAcks, 0u);
        EXPECT_LE(st.maxBufferedBytes, static_cast<std::size_t>(rx));
        EXPECT_GT(st.maxBufferedBytes, static_cast<std::size_t>(rx) / 2); // the buffer was really used
        EXPECT_EQ(st.lastAcknowledgedSourceLine, program.back().sourceLine);
        // The machine ended at the last move's target (4 axes, in machine coordinates).
        EXPECT_DOUBLE_EQ(rig.sim.position()[0], 1999 % 50 + 0.5);
        EXPECT_DOUBLE_EQ(rig.sim.position()[3], (1999 * 13) % 360);
    }
}

TEST(GrblStreamer, LinesCloseToTheBufferSize)
{
    // 62..63 bytes with the newline in a 64-byte buffer: one line in flight at a time.
    std::string src;
    for (int i = 0; i < 200; ++i) {
        std::string l = "G1X" + std::to_string(i) + "Y1F1000N" + std::to_string(i);
        l += "Z-0.";
        while (l.size() < static_cast<std::size_t>(60 + i % 3)) l += '0';
        l += '1';
        src += l + "\n";
    }
    const auto program = prepareProgram(src);
    SimGrblConfig c = fastSim();
    c.rxBufferSize = 64;
    StreamerParams p;
    p.rxBufferSize = 64;
    Rig rig(c, p);
    rig.streamer.startJob(program);
    EXPECT_EQ(rig.streamer.runToCompletion(std::chrono::hours(1)), StreamState::Finished);
    EXPECT_EQ(rig.sim.receivedLines(), texts(program));
    EXPECT_EQ(rig.sim.overflowBytes(), 0u);
    // A line that cannot fit is refused up front.
    GrblStreamer tiny(rig.sim, StreamerParams{16});
    EXPECT_THROW(tiny.startJob({{std::string(16, 'G'), 1}}), fresa::core::InputError);
}

TEST(GrblStreamer, PushMessagesAndGarbageAreNotAcknowledgements)
{
    const auto program = prepareProgram(makeProgram(500));
    SimGrblConfig c = fastSim();
    c.spamPushMessages = true; // [MSG:], <status>, [GC:], $10=1, >G54:ok, [echo:] after every line
    c.garbageEvery = 3;
    c.maxLinesPerRead = 2;
    Rig rig(c, StreamerParams{});
    rig.streamer.startJob(program);
    EXPECT_EQ(rig.streamer.runToCompletion(std::chrono::hours(1)), StreamState::Finished);
    EXPECT_EQ(rig.sim.receivedLines(), texts(program));
    EXPECT_EQ(rig.sim.overflowBytes(), 0u);
    EXPECT_EQ(rig.streamer.stats().acknowledged, program.size());
    EXPECT_EQ(rig.streamer.stats().unexpectedAcks, 0u);
    EXPECT_GT(rig.streamer.stats().pushMessages, 6 * program.size());
}

TEST(GrblStreamer, ErrorMidJobHoldsAndReportsTheSourceLine)
{
    const std::string src = makeProgram(300);
    const auto program = prepareProgram(src);
    SimGrblConfig c = fastSim();
    c.errorOnLine = 120;
    c.errorCode = 33;
    Rig rig(c, StreamerParams{});
    rig.streamer.startJob(program);
    EXPECT_EQ(rig.streamer.runToCompletion(std::chrono::hours(1)), StreamState::Error);
    const auto& st = rig.streamer.stats();
    ASSERT_EQ(st.errors.size(), 1u);
    EXPECT_EQ(st.errors[0].index, 119u);
    EXPECT_EQ(st.errors[0].sourceLine, program[119].sourceLine);
    EXPECT_NE(program[119].sourceLine, 120); // comments and blank lines shift the numbers
    EXPECT_EQ(st.errors[0].code, 33);
    EXPECT_NE(st.message.find("source line " + std::to_string(program[119].sourceLine)), std::string::npos);
    EXPECT_NE(st.message.find("Invalid target"), std::string::npos);
    EXPECT_NE(rig.sim.realtimeReceived().find('!'), std::string::npos); // feed hold sent
    EXPECT_EQ(rig.sim.state(), MachineState::Hold);
    // Streaming stopped: only what was in flight got through, far from the end.
    const auto sentAtError = rig.streamer.stats().sent;
    for (int i = 0; i < 50; ++i) rig.streamer.poll();
    EXPECT_EQ(rig.streamer.stats().sent, sentAtError);
    EXPECT_LT(sentAtError, program.size());
    // The operator chooses to continue.
    rig.streamer.resumeAfterError();
    EXPECT_EQ(rig.streamer.runToCompletion(std::chrono::hours(1)), StreamState::Finished);
    EXPECT_EQ(rig.sim.receivedLines(), texts(program));
}

TEST(GrblStreamer, AlarmStopsTheJobWithTheAlarmText)
{
    const auto program = prepareProgram(makeProgram(2000));
    SimGrblConfig c;
    c.alarmAt = 3s;
    c.alarmCode = 1;
    Rig rig(c, StreamerParams{});
    rig.streamer.startJob(program);
    EXPECT_EQ(rig.streamer.runToCompletion(std::chrono::hours(1)), StreamState::Alarm);
    EXPECT_EQ(rig.streamer.stats().alarmCode, 1);
    EXPECT_NE(rig.streamer.stats().message.find("Hard limit"), std::string::npos);
    EXPECT_NE(rig.streamer.stats().message.find("re-home ($H)"), std::string::npos);
    EXPECT_LT(rig.streamer.stats().sent, program.size());
    // Recovery: reset, unlock, and the controller answers commands again.
    rig.streamer.sendRealtime(Realtime::SoftReset);
    EXPECT_TRUE(rig.streamer.runCommand("$X").ok);
    EXPECT_EQ(rig.sim.state(), MachineState::Idle);
}

TEST(GrblStreamer, DisconnectReportsTheLastAcknowledgedLine)
{
    const auto program = prepareProgram(makeProgram(400));
    SimGrblConfig c = fastSim();
    c.disconnectAfterLines = 150;
    Rig rig(c, StreamerParams{});
    rig.streamer.startJob(program);
    std::int64_t reported = -1;
    std::string message;
    try {
        rig.streamer.runToCompletion(std::chrono::hours(1));
    } catch (const DisconnectedError& e) {
        reported = e.lastAcknowledgedSourceLine();
        message = e.what();
    }
    EXPECT_EQ(rig.streamer.state(), StreamState::Disconnected);
    ASSERT_GT(reported, 0);
    EXPECT_EQ(reported, rig.streamer.stats().lastAcknowledgedSourceLine);
    EXPECT_NE(message.find("source line " + std::to_string(reported)), std::string::npos) << message;
    EXPECT_NE(message.find("link down"), std::string::npos);
    // Every acknowledged line was received by the controller; it never saw more than 150.
    std::size_t acked = rig.streamer.stats().acknowledged;
    EXPECT_EQ(program[acked - 1].sourceLine, reported);
    EXPECT_LE(acked, 150u);
    EXPECT_EQ(rig.sim.receivedLines().size(), 150u);
    // Further polls are quiet, not throwing.
    EXPECT_FALSE(rig.streamer.poll());
}

TEST(GrblStreamer, SendResponseForSettingsAndIdentify)
{
    SimGrblConfig c;
    c.grblHal = true;
    c.rxBufferSize = 1024;
    c.plannerBlocks = 35;
    c.maxLineLength = 256;
    Rig rig(c, StreamerParams{});
    const ControllerInfo info = rig.streamer.identify();
    EXPECT_EQ(info.firmware, Firmware::GrblHal);
    EXPECT_EQ(info.rxBufferSize, 1024);
    EXPECT_EQ(info.axisCount, 4);
    EXPECT_EQ(info.axisLetters, "XYZA");
    EXPECT_EQ(rig.streamer.rxBufferSize(), 1024);
    const CommandResult settings = rig.streamer.runCommand("$$");
    EXPECT_TRUE(settings.ok);
    int settingLines = 0;
    for (const auto& m : settings.responses) settingLines += std::holds_alternative<SettingMessage>(m);
    EXPECT_GT(settingLines, 20);
    EXPECT_TRUE(rig.streamer.runCommand("$110=4000").ok);
    const CommandResult bad = rig.streamer.runCommand("$999=1");
    EXPECT_FALSE(bad.ok);
    EXPECT_EQ(bad.errorCode, 3);
    // A job with EEPROM-writing lines: each goes alone, with nothing else in flight.
    const auto program = prepareProgram("G21\nG0 X10 Y10\nG10 L20 P1 X0 Y0\nG0 X5\n$110=4500\nG1 X0 F500\nG28.1\n");
    std::size_t inFlightAtExclusive = 99;
    rig.streamer.setLogCallback([&](const LogEvent& e) {
        if (e.kind == LogEvent::Kind::Sent && needsSendResponse(e.text))
            inFlightAtExclusive = std::min<std::size_t>(inFlightAtExclusive, rig.streamer.bufferedBytes());
    });
    rig.streamer.startJob(program);
    EXPECT_EQ(rig.streamer.runToCompletion(1h), StreamState::Finished);
    EXPECT_EQ(rig.sim.receivedLines().back(), "G28.1");
    // bufferedBytes() during the Sent event of an exclusive line counts only that line.
    EXPECT_LE(inFlightAtExclusive, 20u);
    // G10 L20 P1 at machine X10 Y10 set the G54 offset to 10, 10.
    EXPECT_DOUBLE_EQ(rig.sim.workOffset()[0], 10.0);
    const auto until = rig.sim.now() + 5s;
    while (rig.sim.now() < until) rig.streamer.poll();
    EXPECT_DOUBLE_EQ((*rig.streamer.machineStatus().wco)[0], 10.0);
}

TEST(GrblStreamer, RealtimeCommandsAreNotCountedAndStatusIsPolledAtMost5Hz)
{
    const auto program = prepareProgram(makeProgram(600));
    SimGrblConfig c;
    c.speedup = 5.0;
    StreamerParams p;
    p.statusIntervalMs = 50; // raised to 200
    Rig rig(c, p);
    rig.streamer.startJob(program);
    for (int i = 0; i < 300; ++i) rig.streamer.poll();
    rig.streamer.sendRealtime(Realtime::FeedOverridePlus10);
    rig.streamer.pause();
    EXPECT_EQ(rig.streamer.state(), StreamState::Paused);
    for (int i = 0; i < 20; ++i) rig.streamer.poll();
    EXPECT_EQ(rig.sim.state(), MachineState::Hold);
    const auto sentWhilePaused = rig.streamer.stats().sent;
    for (int i = 0; i < 20; ++i) rig.streamer.poll();
    EXPECT_EQ(rig.streamer.stats().sent, sentWhilePaused);
    rig.streamer.resume();
    EXPECT_EQ(rig.streamer.runToCompletion(10h), StreamState::Finished);
    EXPECT_EQ(rig.sim.feedOverride(), 110);
    EXPECT_EQ(rig.sim.receivedLines(), texts(program));
    EXPECT_EQ(rig.sim.overflowBytes(), 0u);
    // Status requests: at most one per 200 ms of (simulated) time.
    int queries = 0;
    std::chrono::steady_clock::duration last{-1h};
    for (const auto& e : rig.log) {
        if (e.kind == LogEvent::Kind::Realtime && e.code == '?') {
            ++queries;
            EXPECT_GE(e.time - last, 200ms);
            last = e.time;
        }
    }
    EXPECT_GT(queries, 5);
    EXPECT_GE(rig.streamer.machineStatus().reports, 5u);
    EXPECT_EQ(rig.streamer.machineStatus().mpos->count, 4);
}

TEST(GrblStreamer, StopHoldsThenResets)
{
    const auto program = prepareProgram(makeProgram(1000));
    Rig rig(SimGrblConfig{}, StreamerParams{});
    rig.streamer.startJob(program);
    for (int i = 0; i < 200; ++i) rig.streamer.poll();
    rig.streamer.stop();
    EXPECT_EQ(rig.streamer.runToCompletion(1h), StreamState::Stopped);
    const std::string rt = rig.sim.realtimeReceived();
    const auto hold = rt.find('!');
    ASSERT_NE(hold, std::string::npos);
    EXPECT_NE(rt.find('\x18', hold), std::string::npos);
    EXPECT_EQ(rig.sim.state(), MachineState::Idle); // reset after the hold: position kept, no alarm
    EXPECT_LT(rig.sim.receivedLines().size(), program.size());
}

TEST(GrblStreamer, LogIsDeterministic)
{
    const auto program = prepareProgram(makeProgram(300));
    const auto run = [&] {
        SimGrblConfig c = fastSim();
        c.maxLinesPerRead = 3;
        c.spamPushMessages = true;
        Rig rig(c, StreamerParams{});
        rig.streamer.startJob(program);
        rig.streamer.runToCompletion(1h);
        std::string text;
        for (const auto& e : rig.log)
            text += std::to_string(static_cast<int>(e.kind)) + " " + std::to_string(e.sourceLine) + " " + e.text + " " +
                    std::to_string(e.code) + " " + std::to_string(e.time.count()) + "\n";
        return text;
    };
    const std::string a = run(), b = run();
    EXPECT_EQ(a, b);
    EXPECT_GT(a.size(), 10000u);
}

TEST(GrblSim, ParserErrorsAndCheckMode)
{
    SimGrbl sim;
    GrblStreamer s(sim, StreamerParams{}, [&] { return sim.now(); });
    ASSERT_TRUE(s.awaitWelcome());
    EXPECT_EQ(s.runCommand("G1 X10").errorCode, 22); // no feed yet
    EXPECT_EQ(s.runCommand("G5 X1").errorCode, 20);  // unsupported G code
    EXPECT_TRUE(s.runCommand("G17 G90 G91.1 G94").ok); // GRBL's arc mode, as Fresa's posts write it
    EXPECT_EQ(s.runCommand("G90.1").errorCode, 20);    // absolute arc centres: not in GRBL
    EXPECT_EQ(s.runCommand("G1 X1..2 F10").errorCode, 2);
    EXPECT_EQ(s.runCommand("G0 G1 X1").errorCode, 21);
    EXPECT_EQ(s.runCommand("G0 X1 X2").errorCode, 25);
    EXPECT_EQ(s.runCommand("G0 B1").errorCode, 20); // no B axis on an XYZA machine
    EXPECT_EQ(s.runCommand("$Q").errorCode, 3);
    EXPECT_TRUE(s.runCommand("$C").ok);
    EXPECT_TRUE(s.runCommand("G1 X100 F100").ok); // checked, not moved
    EXPECT_DOUBLE_EQ(sim.position()[0], 0.0);
    EXPECT_TRUE(s.runCommand("$C").ok); // leaves check mode (controller resets)
    EXPECT_TRUE(s.runCommand("$J=G91 A90 F3600").ok);
    s.runToCompletion(1s);
    for (int i = 0; i < 400 && sim.state() != MachineState::Idle; ++i) s.poll();
    EXPECT_NEAR(sim.position()[3], 90.0, 1e-9);
    EXPECT_TRUE(s.runCommand("$H").ok);
    EXPECT_DOUBLE_EQ(sim.position()[3], 0.0);
    // An over-full write is an overflow the simulator records.
    sim.write(std::string(200, 'X'));
    EXPECT_EQ(sim.overflowBytes(), 72u);
}

TEST(GrblSim, DetectsASenderThatOverCountsTheBuffer)
{
    // A sender that believes the buffer is 256 bytes overruns a 128-byte GRBL: the
    // simulator must notice (this is the check every streaming test relies on).
    const auto program = prepareProgram(makeProgram(300));
    StreamerParams p;
    p.rxBufferSize = 256;
    Rig rig(SimGrblConfig{}, p);
    rig.streamer.startJob(program);
    rig.streamer.runToCompletion(1h);
    EXPECT_GT(rig.sim.overflowBytes(), 0u);
    EXPECT_NE(rig.sim.receivedLines(), texts(program));
}

TEST(GrblStreamer, ProgramPauseM0HoldsUntilTheOperatorContinues)
{
    // A manual tool change as Fresa's posts write it: M5, M0, then the next tool's moves.
    const std::string text = "G21 G90 G94\nG1 X10 F600\nM5\n(MSG, change to tool T3)\nM0\nS16000 M3\nG1 X20\n"
                             "G1 Y5\nM30\n";
    Rig rig(fastSim(), {});
    rig.streamer.startJob(prepareProgram(text, "m0.nc"));
    int holds = 0;
    const auto deadline = rig.sim.now() + 120s;
    while (rig.streamer.poll() && rig.sim.now() < deadline) {
        if (!rig.streamer.heldByController()) continue;
        ++holds;
        // Held at the M0: the move before it is done, the one after has not started.
        EXPECT_NEAR(rig.sim.position()[0], 10.0, 1e-9);
        EXPECT_EQ(rig.sim.state(), MachineState::Hold);
        EXPECT_EQ(rig.streamer.state(), StreamState::Running);
        rig.streamer.resume();
        EXPECT_FALSE(rig.streamer.heldByController()); // until a new report shows a new hold
    }
    EXPECT_EQ(holds, 1);
    EXPECT_EQ(rig.streamer.state(), StreamState::Finished) << rig.streamer.stats().message;
    EXPECT_NEAR(rig.sim.position()[0], 20.0, 1e-9);
    EXPECT_NEAR(rig.sim.position()[1], 5.0, 1e-9);

    // A hold the sender asked for is not the controller's.
    Rig user(fastSim(), {});
    user.streamer.startJob(prepareProgram(makeProgram(200), "p.nc"));
    for (int i = 0; i < 50; ++i) user.streamer.poll();
    user.streamer.pause();
    for (int i = 0; i < 50; ++i) user.streamer.poll();
    EXPECT_EQ(user.sim.state(), MachineState::Hold);
    EXPECT_FALSE(user.streamer.heldByController());
}

TEST(GrblStreamer, StopAfterAnErrorResetsTheControllerAndSendsNothingMore)
{
    const auto program = prepareProgram(makeProgram(300));
    SimGrblConfig c = fastSim();
    c.errorOnLine = 60;
    Rig rig(c, StreamerParams{});
    rig.streamer.startJob(program);
    ASSERT_EQ(rig.streamer.runToCompletion(std::chrono::hours(1)), StreamState::Error);
    EXPECT_TRUE(rig.streamer.errorResumable());
    const auto sent = rig.streamer.stats().sent;
    rig.streamer.stop(); // the operator answers "stop" to the error prompt
    EXPECT_FALSE(rig.streamer.errorResumable());
    EXPECT_EQ(rig.streamer.runToCompletion(std::chrono::minutes(1)), StreamState::Stopped);
    EXPECT_NE(rig.sim.realtimeReceived().find('\x18'), std::string::npos); // soft reset
    EXPECT_EQ(rig.streamer.stats().sent, sent);
    EXPECT_NE(rig.streamer.stats().message.find("Stopped by the user"), std::string::npos);
    EXPECT_THROW(rig.streamer.resumeAfterError(), fresa::core::UsageError);
}

TEST(GrblStreamer, IsProgramPauseFindsM0AndM1Only)
{
    EXPECT_TRUE(isProgramPause("M0"));
    EXPECT_TRUE(isProgramPause("M00"));
    EXPECT_TRUE(isProgramPause("G0Z5M0"));
    EXPECT_TRUE(isProgramPause("T3M0")); // a manual tool change as the GRBL posts write it
    EXPECT_TRUE(isProgramPause("M1"));
    EXPECT_FALSE(isProgramPause("M3S1000"));
    EXPECT_FALSE(isProgramPause("M30"));
    EXPECT_FALSE(isProgramPause("M10"));
    EXPECT_FALSE(isProgramPause("G1X10"));
    EXPECT_FALSE(isProgramPause("M0.5"));
}
