// SPDX-License-Identifier: GPL-3.0-or-later
// Issue 6's streaming tests over real links (pty and TCP) to the simulated controller:
// a 100,000-line 4-axis job arrives exactly (none lost, repeated or reordered); the same
// holds under every injected fault (dropped link then resume from the job log, error:N,
// alarm, slow acknowledgements, garbage and push-message spam on the line); feed hold and
// overrides act within one status period.
#include "fresa/machine/grbl_streamer.hpp"
#include "fresa/machine/job_log.hpp"
#include "fresa/machine/pty_transport.hpp"
#include "fresa/machine/resume.hpp"
#include "fresa/machine/sim_server.hpp"
#include "fresa/machine/tcp_transport.hpp"

#include "test_support.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <memory>
#include <string>
#include <vector>

using namespace fresa::machine;
using namespace std::chrono_literals;

namespace {

/// A 4-axis finishing-like raster: `moves` G1 lines with X, Y, Z and A words, a clearance
/// rapid first (the resume preamble takes its safe height from it), comments between.
std::string rasterProgram(int moves)
{
    std::string s = "(stream test: 4-axis raster)\nG21 G90 G94\nG0 Z40\nS12000 M3\nG1 F6000\n";
    s.reserve(static_cast<std::size_t>(moves) * 36);
    for (int i = 0; i < moves; ++i) {
        if (i % 1000 == 0) s += "(pass " + std::to_string(i / 1000) + ")\n";
        const int col = i % 200, row = i / 200;
        s += "G1 X" + std::to_string(col / 4) + "." + std::to_string(col % 4 * 25) + " Y" +
             std::to_string(row % 50) + ".5 Z" + std::to_string(10 + (i * 7) % 13) + "." + std::to_string(i % 10) +
             " A" + std::to_string((row * 3) % 360) + "\n";
    }
    return s + "M5\nG0 Z40\nM30\n";
}

SimServerOptions options(SimServerOptions::Link link)
{
    SimServerOptions o;
    o.link = link;
    o.controller.speedup = 1e6; // motion never holds the stream back: the link is tested
    o.controller.plannerBlocks = 35;
    return o;
}

std::unique_ptr<Transport> connect(const SimServer& s)
{
    if (s.tcpPort() != 0) return std::make_unique<TcpTransport>("127.0.0.1", s.tcpPort());
    return std::make_unique<PtyTransport>(s.ptyPath());
}

std::vector<std::string> texts(const std::vector<StreamLine>& lines, std::size_t from = 0)
{
    std::vector<std::string> t;
    for (std::size_t i = from; i < lines.size(); ++i) t.push_back(lines[i].text);
    return t;
}

/// The lines the controller received from index `from` on, without the commands the
/// sender itself issued ($I, $X, $$ ...).
std::vector<std::string> jobLinesReceived(const SimServer& s, std::size_t from = 0)
{
    const auto all = s.receivedLines();
    std::vector<std::string> out;
    for (std::size_t i = from; i < all.size(); ++i)
        if (all[i].empty() || all[i][0] != '$') out.push_back(all[i]);
    return out;
}

void streamWhole(SimServerOptions::Link link, int moves)
{
    SimServer server(options(link));
    const auto link0 = connect(server);
    GrblStreamer streamer(*link0);
    ASSERT_TRUE(streamer.awaitWelcome(3s));
    const auto job = prepareProgram(rasterProgram(moves), "raster.nc");
    ASSERT_GE(job.size(), static_cast<std::size_t>(moves));
    streamer.startJob(job);
    ASSERT_EQ(streamer.runToCompletion(120s), StreamState::Finished) << streamer.stats().message;
    EXPECT_EQ(streamer.stats().acknowledged, job.size());
    EXPECT_EQ(streamer.stats().unexpectedAcks, 0u);
    EXPECT_EQ(server.overflowBytes(), 0u);
    EXPECT_TRUE(jobLinesReceived(server) == texts(job)) << "lines lost, repeated or reordered";
}

} // namespace

TEST(StreamFaults, HundredThousandLinesOverAPtyArriveExactly) { streamWhole(SimServerOptions::Link::Pty, 100000); }

TEST(StreamFaults, HundredThousandLinesOverTcpArriveExactly) { streamWhole(SimServerOptions::Link::Tcp, 100000); }

TEST(StreamFaults, SlowAcknowledgementsGarbageAndPushSpamLoseNothing)
{
    for (const int fault : {0, 1, 2}) {
        SCOPED_TRACE(fault == 0 ? "slow acks" : fault == 1 ? "garbage lines" : "push spam");
        SimServerOptions o = options(SimServerOptions::Link::Pty);
        if (fault == 0) o.controller.maxLinesPerRead = 1; // one ok per pump step: acks trickle in
        if (fault == 1) o.controller.garbageEvery = 7;
        if (fault == 2) o.controller.spamPushMessages = true;
        SimServer server(o);
        const auto link = connect(server);
        GrblStreamer streamer(*link);
        ASSERT_TRUE(streamer.awaitWelcome(3s));
        const auto job = prepareProgram(rasterProgram(fault == 0 ? 3000 : 20000), "f.nc");
        streamer.startJob(job);
        ASSERT_EQ(streamer.runToCompletion(120s), StreamState::Finished) << streamer.stats().message;
        EXPECT_EQ(streamer.stats().unexpectedAcks, 0u);
        EXPECT_EQ(server.overflowBytes(), 0u);
        EXPECT_TRUE(jobLinesReceived(server) == texts(job));
        if (fault != 0) EXPECT_GT(streamer.stats().pushMessages, job.size() / 8);
    }
}

TEST(StreamFaults, ErrorMidJobThenContinueDeliversEveryLineOnce)
{
    for (const auto link : {SimServerOptions::Link::Pty, SimServerOptions::Link::Tcp}) {
        SimServerOptions o = options(link);
        o.controller.errorOnLine = 7000;
        o.controller.errorCode = 33;
        SimServer server(o);
        const auto t = connect(server);
        GrblStreamer streamer(*t);
        ASSERT_TRUE(streamer.awaitWelcome(3s));
        const auto job = prepareProgram(rasterProgram(20000), "e.nc");
        streamer.startJob(job);
        ASSERT_EQ(streamer.runToCompletion(60s), StreamState::Error);
        ASSERT_EQ(streamer.stats().errors.size(), 1u);
        EXPECT_EQ(streamer.stats().errors[0].index, 6999u);
        EXPECT_TRUE(streamer.errorResumable());
        streamer.resumeAfterError(); // the operator chose to continue
        ASSERT_EQ(streamer.runToCompletion(60s), StreamState::Finished) << streamer.stats().message;
        EXPECT_TRUE(jobLinesReceived(server) == texts(job));
        EXPECT_EQ(server.overflowBytes(), 0u);
    }
}

TEST(StreamFaults, DroppedLinkThenResumeFromTheJobLogCoversTheFile)
{
    for (const auto link : {SimServerOptions::Link::Pty, SimServerOptions::Link::Tcp}) {
        SCOPED_TRACE(link == SimServerOptions::Link::Pty ? "pty" : "tcp");
        fresa::test::TempDir dir;
        SimServerOptions o = options(link);
        o.controller.disconnectAfterLines = 9000; // the cable comes out mid-job
        SimServer server(o);
        const std::string text = rasterProgram(20000);
        const auto job = prepareProgram(text, "d.nc");
        const std::string logPath = (dir / "d.joblog").string();
        {
            const auto t = connect(server);
            GrblStreamer streamer(*t);
            ASSERT_TRUE(streamer.awaitWelcome(3s));
            JobLog log(logPath);
            streamer.setLogCallback([&](const LogEvent& e) { log.record(e); });
            log.begin("d.nc", job.size(), t->describe());
            streamer.startJob(job);
            EXPECT_THROW(streamer.runToCompletion(60s), DisconnectedError);
        }
        const std::vector<std::string> first = jobLinesReceived(server);
        const JobLogSummary summary = readJobLog(logPath);
        ASSERT_GT(summary.lastAcknowledgedSourceLine, 0);
        ASSERT_FALSE(summary.endState.has_value()); // the log ends as after a crash

        // Plug back in, unlock (the reset mid-motion raised ALARM:3), resume after the
        // log's last acknowledged line with the state rebuilt.
        server.replug();
        const std::size_t mark = server.receivedLines().size();
        const ResumePlan plan = planResume(text, "d.nc", summary.lastAcknowledgedSourceLine + 1);
        const auto t = connect(server);
        GrblStreamer streamer(*t);
        ASSERT_TRUE(streamer.awaitWelcome(3s));
        (void)streamer.runCommand("$X", 3s);
        streamer.startJob(plan.lines);
        ASSERT_EQ(streamer.runToCompletion(60s), StreamState::Finished) << streamer.stats().message;
        const std::vector<std::string> second = jobLinesReceived(server, mark);
        // The second session got the preamble, then exactly the file from the resume line.
        ASSERT_TRUE(second == texts(plan.lines));
        // The first session got a prefix of the file; the two overlap or meet, no gap.
        const auto k = static_cast<std::size_t>(
            std::find_if(job.begin(), job.end(), [&](const StreamLine& l) { return l.sourceLine == plan.resumeLine; }) -
            job.begin());
        ASSERT_LE(first.size(), job.size());
        EXPECT_TRUE(std::equal(first.begin(), first.end(), texts(job).begin())) << "session 1 is not a prefix";
        EXPECT_LE(k, first.size()) << "lines between the sessions were never received";
        EXPECT_TRUE(std::equal(job.begin() + static_cast<long>(k), job.end(), plan.lines.begin() + static_cast<long>(plan.preambleLines),
                               [](const StreamLine& a, const StreamLine& b) { return a == b; }));
        EXPECT_EQ(server.overflowBytes(), 0u);
    }
}

TEST(StreamFaults, AlarmStopsThenUnlockAndResumeFinishTheFile)
{
    SimServer server(options(SimServerOptions::Link::Tcp));
    const std::string text = rasterProgram(20000);
    const auto t = connect(server);
    GrblStreamer streamer(*t);
    ASSERT_TRUE(streamer.awaitWelcome(3s));
    streamer.startJob(prepareProgram(text, "a.nc"));
    // A limit switch trips mid-job.
    while (streamer.poll() && streamer.stats().acknowledged < 5000) {
    }
    server.injectAlarm(1);
    ASSERT_EQ(streamer.runToCompletion(120s), StreamState::Alarm);
    ASSERT_EQ(streamer.stats().alarmCode.value_or(0), 1);
    EXPECT_NE(streamer.stats().message.find("Hard limit"), std::string::npos) << streamer.stats().message;
    const std::int64_t lastAck = streamer.stats().lastAcknowledgedSourceLine;
    ASSERT_GT(lastAck, 0);
    // Reset and unlock, then resume after the last acknowledged line.
    streamer.sendRealtime(Realtime::SoftReset);
    ASSERT_TRUE(streamer.awaitWelcome(3s));
    (void)streamer.runCommand("$X", 3s);
    const std::size_t mark = server.receivedLines().size();
    const ResumePlan plan = planResume(text, "a.nc", lastAck + 1);
    streamer.startJob(plan.lines);
    ASSERT_EQ(streamer.runToCompletion(120s), StreamState::Finished) << streamer.stats().message;
    EXPECT_TRUE(jobLinesReceived(server, mark) == texts(plan.lines));
}

TEST(StreamFaults, FeedHoldAndOverridesActWithinOneStatusPeriod)
{
    SimServerOptions o = options(SimServerOptions::Link::Pty);
    o.controller.speedup = 1; // real time: the job keeps running while we watch
    SimServer server(o);
    const auto t = connect(server);
    GrblStreamer streamer(*t);
    ASSERT_TRUE(streamer.awaitWelcome(3s));
    streamer.startJob(prepareProgram(rasterProgram(2000), "o.nc"));
    const auto pollFor = [&](std::chrono::milliseconds d) {
        const auto until = std::chrono::steady_clock::now() + d;
        while (std::chrono::steady_clock::now() < until) streamer.poll();
    };
    pollFor(300ms);
    ASSERT_EQ(streamer.machineStatus().state, MachineState::Run);
    // "Within one status period": a report requested after the command already shows it.
    // The request outstanding when the command goes out may have been answered before the
    // controller saw it, so the second report from now is the first that must show it.
    // Counting reports instead of milliseconds keeps the test independent of the load.
    const auto nextReports = [&](std::uint64_t n) {
        const auto target = streamer.machineStatus().reports + n;
        const auto until = std::chrono::steady_clock::now() + 5s;
        while (streamer.machineStatus().reports < target && std::chrono::steady_clock::now() < until) streamer.poll();
        ASSERT_GE(streamer.machineStatus().reports, target) << "no status reports";
    };
    streamer.sendRealtime(Realtime::FeedOverridePlus10);
    nextReports(2);
    ASSERT_TRUE(streamer.machineStatus().overrides.has_value());
    EXPECT_EQ((*streamer.machineStatus().overrides)[0], 110);
    server.inspect([](const SimGrbl& sim) { EXPECT_EQ(sim.feedOverride(), 110); });
    streamer.sendRealtime(Realtime::RapidOverride25);
    streamer.sendRealtime(Realtime::SpindleOverrideMinus10);
    nextReports(2);
    EXPECT_EQ((*streamer.machineStatus().overrides)[1], 25);
    EXPECT_EQ((*streamer.machineStatus().overrides)[2], 90);

    // Feed hold: the controller holds at once.
    streamer.pause();
    nextReports(2);
    EXPECT_EQ(streamer.machineStatus().state, MachineState::Hold);
    // Nothing moves while held.
    AxisVector a, b;
    server.inspect([&](const SimGrbl& sim) { a = sim.position(); });
    pollFor(300ms);
    server.inspect([&](const SimGrbl& sim) { b = sim.position(); });
    EXPECT_TRUE(a == b);
    streamer.resume();
    pollFor(300ms);
    EXPECT_EQ(streamer.machineStatus().state, MachineState::Run);
    streamer.stop();
    EXPECT_EQ(streamer.runToCompletion(5s), StreamState::Stopped);
}
