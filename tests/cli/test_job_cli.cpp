// SPDX-License-Identifier: GPL-3.0-or-later
// End-to-end tests of `fresa job`: a plan folder of the demo model -> programs, setup sheet,
// job.json; determinism; LinuxCNC's rs274 accepts the .ngc programs; bad inputs.
#include "test_support.hpp"

#include "fresa/machine/grbl_streamer.hpp"
#include "fresa/machine/job_log.hpp"
#include "fresa/machine/pty_transport.hpp"
#include "fresa/machine/resume.hpp"
#include "fresa/machine/sim_server.hpp"
#include "fresa/machine/tcp_transport.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <fstream>
#include <functional>
#include <memory>
#include <regex>
#include <unistd.h>

namespace {

namespace fs = std::filesystem;
using fresa::test::RunResult;
using fresa::test::TempDir;

std::string q(const fs::path& p) { return "'" + p.string() + "'"; }
RunResult run(const std::string& args) { return fresa::test::runFresa(args, 300); }

std::string slurp(const fs::path& p)
{
    std::ifstream in(p, std::ios::binary);
    return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

const fs::path& demo()
{
    static const fs::path p = fresa::test::sourceDir() / "resources" / "demo" / "figurine.stl";
    return p;
}

const std::string kFastPlan = " --axis-candidates 300 --side-directions 36 --taubin-iterations 50";
const std::string kFastJob = " --grid-cell 0.5 --rest-resolution 0.5 --scallop 0.05 --finish-sample-step 0.2";

/// One plan folder of the demo model for the whole file (its own folder: a TempDir is
/// named after the running test and would be wiped by that test's own TempDir).
struct SharedDir {
    fs::path path = fs::temp_directory_path() / ("fresa-test-job-plan-" + std::to_string(::getpid()));
    SharedDir() { fs::remove_all(path); fs::create_directories(path); }
    ~SharedDir() { std::error_code ec; fs::remove_all(path, ec); }
};

const fs::path& planDir()
{
    static SharedDir shared;
    static const fs::path dir = [] {
        const fs::path d = shared.path / "plan";
        const RunResult r = run("plan " + q(demo()) + " -o " + q(d) + kFastPlan);
        EXPECT_EQ(r.exitCode, 0) << r.output;
        return d;
    }();
    return dir;
}

std::vector<fs::path> programs(const fs::path& dir, const std::string& ext)
{
    std::vector<fs::path> out;
    for (const auto& e : fs::directory_iterator(dir))
        if (std::regex_match(e.path().filename().string(), std::regex(R"(\d\d-.+\.)" + ext))) out.push_back(e.path());
    std::sort(out.begin(), out.end());
    return out;
}

TEST(CliJob, FromAPlanFolderDeterministic)
{
    TempDir tmp;
    RunResult r = run("job " + q(planDir()) + " --model " + q(demo()) + " -o " + q(tmp / "a") + kFastJob);
    ASSERT_EQ(r.exitCode, 0) << r.output;
    EXPECT_NE(r.output.find("total estimated machining time"), std::string::npos) << r.output;
    r = run("job " + q(planDir()) + " -o " + q(tmp / "b") + kFastJob);
    ASSERT_EQ(r.exitCode, 0) << r.output;
    const auto a = programs(tmp / "a", "tap"), b = programs(tmp / "b", "tap");
    ASSERT_GE(a.size(), 3u) << "expected side setups and two ends";
    ASSERT_EQ(a.size(), b.size());
    for (std::size_t i = 0; i < a.size(); ++i) {
        EXPECT_EQ(a[i].filename(), b[i].filename());
        EXPECT_EQ(slurp(a[i]), slurp(b[i])) << a[i] << " differs between two identical runs";
        EXPECT_NE(slurp(a[i]).find("M30"), std::string::npos) << a[i];
    }
    EXPECT_EQ(slurp(tmp / "a" / "job.json"), slurp(tmp / "b" / "job.json"));
    const std::string sheet = slurp(tmp / "a" / "setup-sheet.html");
    EXPECT_NE(sheet.find("<svg"), std::string::npos);
    EXPECT_NE(sheet.find("Total estimated time"), std::string::npos);
    EXPECT_EQ(programs(tmp / "a", "tap").front().filename().string().substr(0, 3), "01-");
}

TEST(CliJob, LinuxCncProgramsAcceptedByRs274)
{
    const fs::path rs274 = "/usr/bin/rs274";
    if (!fs::exists(rs274)) GTEST_SKIP() << "rs274 not found: install Debian's linuxcnc-uspace";
    TempDir tmp;
    const RunResult r = run("job " + q(planDir()) + " --post linuxcnc -o " + q(tmp / "j") + kFastJob);
    ASSERT_EQ(r.exitCode, 0) << r.output;
    const auto files = programs(tmp / "j", "ngc");
    ASSERT_FALSE(files.empty());
    for (const auto& f : files) {
        const fs::path log = tmp / (f.filename().string() + ".log");
        const std::string cmd = rs274.string() + " -g " + q(f) + " < /dev/null > " + q(log) + " 2>&1";
        EXPECT_EQ(std::system(cmd.c_str()), 0) << f << " refused by rs274:\n" << slurp(log).substr(0, 4000);
        EXPECT_NE(slurp(log).find("PROGRAM_END()"), std::string::npos) << f;
    }
}

TEST(CliJob, BadInputs)
{
    TempDir tmp;
    // A plan folder checked against another model.
    const fs::path other = tmp / "other.stl";
    std::ofstream(other, std::ios::binary) << slurp(demo()) << " ";
    RunResult r = run("job " + q(planDir()) + " --model " + q(other) + " -o " + q(tmp / "x"));
    EXPECT_EQ(r.exitCode, 1) << r.output;
    EXPECT_NE(r.output.find("another model"), std::string::npos) << r.output;
    EXPECT_FALSE(fs::exists(tmp / "x" / "job.json"));
    // GRBL 1.1 cannot run the side setups (no A axis).
    r = run("job " + q(planDir()) + " --post grbl -o " + q(tmp / "g") + kFastJob);
    EXPECT_EQ(r.exitCode, 1) << r.output;
    EXPECT_NE(r.output.find("GRBL"), std::string::npos) << r.output;
    EXPECT_FALSE(fs::exists(tmp / "g" / "job.json"));
    // Not a plan folder.
    fs::create_directories(tmp / "empty");
    r = run("job " + q(tmp / "empty") + " -o " + q(tmp / "e"));
    EXPECT_EQ(r.exitCode, 1) << r.output;
    EXPECT_NE(r.output.find("plan.json"), std::string::npos) << r.output;
    // Unknown material and machine.
    r = run("job " + q(planDir()) + " --material steel -o " + q(tmp / "m"));
    EXPECT_EQ(r.exitCode, 2) << r.output;
    r = run("job " + q(planDir()) + " --machine nope -o " + q(tmp / "m"));
    EXPECT_EQ(r.exitCode, 1) << r.output;
    EXPECT_NE(r.output.find("stepcraft-2840-4th-axis"), std::string::npos) << "the message lists the profiles: " << r.output;
}

} // namespace

// Issue 6's "done when": the programs of a real job (grblHAL post) stream to the simulated
// controller with no line lost under each fault: a pulled cable (then resume from the job
// log), error:N (then continue), an alarm (then unlock and resume), slow acknowledgements
// and garbage on the line. The M0 tool-change pauses are answered as an operator would.
namespace {

using namespace std::chrono_literals;
namespace m = fresa::machine;

/// Streams `lines`, continuing at every controller hold (M0); returns the end state.
m::StreamState streamAnsweringPauses(m::GrblStreamer& s, const std::vector<m::StreamLine>& lines,
                                     const std::function<void()>& during = {})
{
    s.startJob(lines);
    const auto deadline = std::chrono::steady_clock::now() + 120s;
    while (s.poll() && std::chrono::steady_clock::now() < deadline) {
        if (s.heldByController()) s.resume();
        if (during) during();
    }
    return s.state();
}

std::vector<std::string> jobLines(const std::vector<std::string>& received, std::size_t from = 0)
{
    std::vector<std::string> out;
    for (std::size_t i = from; i < received.size(); ++i)
        if (received[i].empty() || received[i][0] != '$') out.push_back(received[i]);
    return out;
}

std::vector<std::string> texts(const std::vector<m::StreamLine>& l, std::size_t from = 0)
{
    std::vector<std::string> t;
    for (std::size_t i = from; i < l.size(); ++i) t.push_back(l[i].text);
    return t;
}

} // namespace

TEST(CliJob, GrblHalJobProgramsStreamWithoutLossUnderEveryFault)
{
    TempDir tmp;
    const RunResult r = run("job " + q(planDir()) + " --post grblhal -o " + q(tmp / "g") + kFastJob);
    ASSERT_EQ(r.exitCode, 0) << r.output;
    const auto progs = programs(tmp / "g", "nc");
    ASSERT_GE(progs.size(), 5u);
    for (std::size_t p = 0; p < 5; ++p) {
        SCOPED_TRACE(progs[p].filename().string());
        const std::string text = slurp(progs[p]);
        const auto job = m::prepareProgram(text, progs[p].string());
        m::SimServerOptions o;
        o.link = p % 2 == 0 ? m::SimServerOptions::Link::Pty : m::SimServerOptions::Link::Tcp;
        o.controller.grblHal = true;
        o.controller.rxBufferSize = 1024;
        o.controller.plannerBlocks = 35;
        o.controller.maxLineLength = 256;
        o.controller.speedup = 1e6;
        const std::size_t mid = job.size() / 2;
        if (p == 0) o.controller.disconnectAfterLines = static_cast<int>(mid);
        if (p == 1) o.controller.errorOnLine = static_cast<int>(mid);
        if (p == 3) o.controller.maxLinesPerRead = 1;
        if (p == 4) o.controller.garbageEvery = 5;
        m::SimServer server(o);
        const auto open = [&] {
            return o.link == m::SimServerOptions::Link::Tcp
                       ? std::unique_ptr<m::Transport>(std::make_unique<m::TcpTransport>("127.0.0.1", server.tcpPort()))
                       : std::unique_ptr<m::Transport>(std::make_unique<m::PtyTransport>(server.ptyPath()));
        };
        auto link = open();
        m::StreamerParams sp;
        auto streamer = std::make_unique<m::GrblStreamer>(*link, sp);
        ASSERT_TRUE(streamer->awaitWelcome(3s));
        streamer->identify(3s);
        if (p == 0) {
            // The cable comes out halfway; the log says where to resume.
            const std::string logPath = (tmp / "p0.joblog").string();
            {
                m::JobLog log(logPath);
                streamer->setLogCallback([&](const m::LogEvent& e) { log.record(e); });
                EXPECT_THROW(streamAnsweringPauses(*streamer, job), m::DisconnectedError);
            }
            const auto first = jobLines(server.receivedLines());
            const auto summary = m::readJobLog(logPath);
            streamer.reset();
            link.reset();
            server.replug();
            const std::size_t mark = server.receivedLines().size();
            const m::ResumePlan plan = m::planResume(text, progs[p].string(), summary.lastAcknowledgedSourceLine + 1);
            link = open();
            streamer = std::make_unique<m::GrblStreamer>(*link, sp);
            ASSERT_TRUE(streamer->awaitWelcome(3s));
            (void)streamer->runCommand("$X", 3s);
            ASSERT_EQ(streamAnsweringPauses(*streamer, plan.lines), m::StreamState::Finished);
            EXPECT_TRUE(jobLines(server.receivedLines(), mark) == texts(plan.lines));
            const std::vector<std::string> all = texts(job);
            ASSERT_LE(first.size(), all.size());
            EXPECT_TRUE(std::equal(first.begin(), first.end(), all.begin()));
            const auto k = static_cast<std::size_t>(
                std::find_if(job.begin(), job.end(), [&](const m::StreamLine& l) { return l.sourceLine == plan.resumeLine; }) -
                job.begin());
            EXPECT_LE(k, first.size()) << "a gap between the sessions";
        } else if (p == 1) {
            ASSERT_EQ(streamAnsweringPauses(*streamer, job), m::StreamState::Error);
            streamer->resumeAfterError();
            const auto deadline = std::chrono::steady_clock::now() + 120s;
            while (streamer->poll() && std::chrono::steady_clock::now() < deadline)
                if (streamer->heldByController()) streamer->resume();
            EXPECT_EQ(streamer->state(), m::StreamState::Finished) << streamer->stats().message;
            EXPECT_TRUE(jobLines(server.receivedLines()) == texts(job));
        } else if (p == 2) {
            bool fired = false;
            const auto state = streamAnsweringPauses(*streamer, job, [&] {
                if (!fired && streamer->stats().acknowledged > mid) {
                    server.injectAlarm(1);
                    fired = true;
                }
            });
            ASSERT_EQ(state, m::StreamState::Alarm);
            const std::int64_t lastAck = streamer->stats().lastAcknowledgedSourceLine;
            streamer->sendRealtime(m::Realtime::SoftReset);
            ASSERT_TRUE(streamer->awaitWelcome(3s));
            (void)streamer->runCommand("$X", 3s);
            const std::size_t mark = server.receivedLines().size();
            const m::ResumePlan plan = m::planResume(text, progs[p].string(), lastAck + 1);
            ASSERT_EQ(streamAnsweringPauses(*streamer, plan.lines), m::StreamState::Finished);
            EXPECT_TRUE(jobLines(server.receivedLines(), mark) == texts(plan.lines));
        } else {
            ASSERT_EQ(streamAnsweringPauses(*streamer, job), m::StreamState::Finished) << streamer->stats().message;
            EXPECT_TRUE(jobLines(server.receivedLines()) == texts(job));
        }
        EXPECT_EQ(server.overflowBytes(), 0u);
    }
}
