// SPDX-License-Identifier: GPL-3.0-or-later
// End-to-end: `fresa controller-sim --pty` in the background, `fresa send` to it.
#include "test_support.hpp"

#include "fresa/machine/job_log.hpp"

#include <gtest/gtest.h>

#include <chrono>
#include <csignal>
#include <cstdio>
#include <fcntl.h>
#include <fstream>
#include <poll.h>
#include <sys/wait.h>
#include <thread>
#include <unistd.h>

namespace {

namespace fs = std::filesystem;
using fresa::test::TempDir;
using namespace std::chrono_literals;

using fresa::test::RunResult;
RunResult run(const std::string& args) { return fresa::test::runFresa(args, 60); }

std::string q(const fs::path& p)
{
    std::string s = "'";
    s += p.string();
    s += '\'';
    return s;
}

/// `fresa controller-sim ARGS` as a child with our pipe as its stdin (closing it ends the
/// simulator) and its first stdout line read with a deadline. Killed in the destructor.
class BackgroundSim {
public:
    explicit BackgroundSim(const std::vector<std::string>& args)
    {
        int in[2], out[2];
        if (::pipe2(in, O_CLOEXEC) != 0 || ::pipe2(out, O_CLOEXEC) != 0) return;
        pid_ = ::fork();
        if (pid_ == 0) {
            ::dup2(in[0], 0);
            ::dup2(out[1], 1);
            std::vector<std::string> argv{fresa::test::fresaExecutable().string(), "controller-sim"};
            argv.insert(argv.end(), args.begin(), args.end());
            std::vector<char*> cargv;
            for (auto& a : argv) cargv.push_back(a.data());
            cargv.push_back(nullptr);
            ::execv(cargv[0], cargv.data());
            ::_exit(127);
        }
        ::close(in[0]);
        ::close(out[1]);
        stdin_ = in[1];
        stdout_ = out[0];
        const auto deadline = std::chrono::steady_clock::now() + 10s;
        while (firstLine_.find('\n') == std::string::npos && std::chrono::steady_clock::now() < deadline) {
            pollfd p{stdout_, POLLIN, 0};
            if (::poll(&p, 1, 100) <= 0) continue;
            char c[256];
            const ssize_t r = ::read(stdout_, c, sizeof c);
            if (r <= 0) break;
            firstLine_.append(c, static_cast<std::size_t>(r));
        }
        if (const auto nl = firstLine_.find('\n'); nl != std::string::npos) firstLine_.resize(nl);
    }
    ~BackgroundSim() { stop(); }

    const std::string& firstLine() const { return firstLine_; }

    /// Closes its stdin and waits (bounded) for it to exit; returns its exit code, or -1
    /// when it had to be killed.
    int stop()
    {
        if (pid_ <= 0) return -1;
        if (stdin_ >= 0) ::close(stdin_);
        stdin_ = -1;
        int status = 0;
        int code = -1;
        const auto deadline = std::chrono::steady_clock::now() + 5s;
        for (;;) {
            const pid_t r = ::waitpid(pid_, &status, WNOHANG);
            if (r == pid_) {
                code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
                break;
            }
            if (std::chrono::steady_clock::now() > deadline) {
                ::kill(pid_, SIGKILL);
                ::waitpid(pid_, &status, 0);
                break;
            }
            std::this_thread::sleep_for(10ms);
        }
        if (stdout_ >= 0) ::close(stdout_);
        stdout_ = -1;
        pid_ = -1;
        return code;
    }

private:
    pid_t pid_ = -1;
    int stdin_ = -1, stdout_ = -1;
    std::string firstLine_;
};

bool sendIsRegistered()
{
    return run("--help").output.find("controller-sim") != std::string::npos;
}

std::string program(int moves)
{
    std::string s = "(cli test)\nG21 G90 G94\nG1 F6000\n";
    for (int i = 0; i < moves; ++i)
        s += "G1 X" + std::to_string(i % 10) + " Y" + std::to_string(i % 4) + " A" + std::to_string(i % 6) + "\n";
    return s + "M5\n";
}

} // namespace

TEST(MachineCli, SendStreamsAFileToTheSimulatorOverAPty)
{
    if (!sendIsRegistered()) GTEST_SKIP() << "send/controller-sim are not registered in this fresa build";
    TempDir dir;
    const fs::path prog = dir / "prog.nc";
    std::ofstream(prog) << program(120);
    BackgroundSim sim({"--pty", "--speedup", "500"});
    ASSERT_EQ(sim.firstLine().rfind("pty /dev/pts/", 0), 0u) << "'" << sim.firstLine() << "'";
    const std::string port = sim.firstLine().substr(4);
    const fs::path log = dir / "prog.joblog";
    const RunResult r = run("send " + q(prog) + " --port " + port + " --log " + q(log));
    EXPECT_EQ(r.exitCode, 0) << r.output;
    EXPECT_NE(r.output.find("123 lines acknowledged"), std::string::npos) << r.output;
    const auto s = fresa::machine::readJobLog(log.string());
    EXPECT_EQ(s.endState.value_or(""), "Finished");
    EXPECT_EQ(s.acknowledged, 123u);
    EXPECT_EQ(s.lastAcknowledgedSourceLine, 124); // line 1, a comment, is not sent
    EXPECT_FALSE(s.truncatedTail);
    // A second sender session on the same simulator works too (the default log name).
    std::this_thread::sleep_for(50ms);
    const RunResult again = run("send " + q(prog) + " --port " + port + " --log " + q(dir / "again.joblog"));
    EXPECT_EQ(again.exitCode, 0) << again.output;
    EXPECT_EQ(sim.stop(), 0) << "the simulator did not exit cleanly when its stdin closed";
}

TEST(MachineCli, CheckModeReportsEveryErrorLineAndExitsOne)
{
    if (!sendIsRegistered()) GTEST_SKIP() << "send/controller-sim are not registered in this fresa build";
    TempDir dir;
    const fs::path prog = dir / "bad.nc";
    std::ofstream(prog) << "G21 G90\nG1 F3000\nG1 X1\nG5 X2\nG1 Y3\nG1 X1 Y1 Z1 Z2\nM5\n";
    BackgroundSim sim({"--pty", "--speedup", "500"});
    ASSERT_EQ(sim.firstLine().rfind("pty ", 0), 0u) << sim.firstLine();
    const RunResult r = run("send " + q(prog) + " --port " + sim.firstLine().substr(4) + " --check --log " +
                            q(dir / "bad.joblog"));
    EXPECT_EQ(r.exitCode, 1) << r.output;
    EXPECT_NE(r.output.find("line 4 'G5X2'"), std::string::npos) << r.output;
    EXPECT_NE(r.output.find("line 6 'G1X1Y1Z1Z2'"), std::string::npos) << r.output;
    EXPECT_NE(r.output.find("error:20"), std::string::npos) << r.output;
    const auto s = fresa::machine::readJobLog((dir / "bad.joblog").string());
    EXPECT_EQ(s.errorLines, (std::vector<std::int64_t>{4, 6}));
}

TEST(MachineCli, SendOverTcpAndUsageErrors)
{
    if (!sendIsRegistered()) GTEST_SKIP() << "send/controller-sim are not registered in this fresa build";
    TempDir dir;
    const fs::path prog = dir / "t.nc";
    std::ofstream(prog) << program(30);
    BackgroundSim sim({"--tcp", "0", "--grblhal", "--speedup", "500"});
    ASSERT_EQ(sim.firstLine().rfind("tcp 127.0.0.1:", 0), 0u) << sim.firstLine();
    const std::string port = "tcp:" + sim.firstLine().substr(4);
    RunResult r = run("send " + q(prog) + " --port " + port + " --log " + q(dir / "t.joblog"));
    EXPECT_EQ(r.exitCode, 0) << r.output;
    EXPECT_NE(r.output.find("grblHAL"), std::string::npos) << r.output;
    r = run("send " + q(prog));
    EXPECT_EQ(r.exitCode, 2) << r.output;
    EXPECT_NE(r.output.find("--port"), std::string::npos) << r.output;
    r = run("send " + q(prog) + " --port /dev/ttyFRESA_NONE --log " + q(dir / "x.joblog"));
    EXPECT_EQ(r.exitCode, 1) << r.output;
    EXPECT_NE(r.output.find("not found"), std::string::npos) << r.output;
    r = run("send " + q(dir / "missing.nc") + " --port " + port);
    EXPECT_EQ(r.exitCode, 1) << r.output;
    EXPECT_NE(r.output.find("missing.nc"), std::string::npos) << r.output;
}

TEST(MachineCli, SeveralFilesWithAToolChangePauseAndTheOperatorsAnswers)
{
    if (!sendIsRegistered()) GTEST_SKIP() << "send/controller-sim are not registered in this fresa build";
    TempDir dir;
    const fs::path a = dir / "01-side.nc", b = dir / "02-end.nc";
    std::ofstream(a) << "(Program: 01-side.nc)\n(Clamp the stock in the chuck)\nG21 G90 G94\nG0 Z10\nG1 X5 F1200\n"
                        "M5\n(MSG, change to tool T3 Ball 1 mm)\nM0\nS12000 M3\nG1 X10 A30\nM5\n";
    std::ofstream(b) << "(Program: 02-end.nc)\n(Mount the part in the mold)\nG21 G90 G94\nG0 Z10\nG1 Y5 F1200\nM5\n";
    const fs::path answers = dir / "answers.txt";
    std::ofstream(answers) << "\n\n"; // continue after the M0, then start the second program
    BackgroundSim sim({"--pty", "--speedup", "500"});
    ASSERT_EQ(sim.firstLine().rfind("pty ", 0), 0u) << sim.firstLine();
    const std::string port = sim.firstLine().substr(4);
    RunResult r = run("send " + q(a) + " " + q(b) + " --port " + port + " --log " + q(dir / "j.joblog") + " < " +
                      q(answers));
    EXPECT_EQ(r.exitCode, 0) << r.output;
    EXPECT_NE(r.output.find("program paused (M0, line 8): change to tool T3 Ball 1 mm"), std::string::npos) << r.output;
    EXPECT_NE(r.output.find("next program 2 of 2"), std::string::npos) << r.output;
    EXPECT_NE(r.output.find("(Mount the part in the mold)"), std::string::npos) << r.output;
    EXPECT_NE(r.output.find("sent " + a.string()), std::string::npos) << r.output;
    EXPECT_NE(r.output.find("sent " + b.string()), std::string::npos) << r.output;
    const auto s = fresa::machine::readJobLog((dir / "j.joblog").string());
    EXPECT_EQ(s.jobs, 2u);
    EXPECT_EQ(s.endState.value_or(""), "Finished");

    // Nobody at the machine (stdin closed): the pause stops the job, with where to resume.
    std::this_thread::sleep_for(50ms);
    r = run("send " + q(a) + " --port " + port + " --log " + q(dir / "k.joblog") + " < /dev/null");
    EXPECT_EQ(r.exitCode, 1) << r.output;
    EXPECT_NE(r.output.find("no operator input"), std::string::npos) << r.output;
    EXPECT_NE(r.output.find("--from-line"), std::string::npos) << r.output;
}

TEST(MachineCli, ResumeFromALineSendsThePreambleThenTheRest)
{
    if (!sendIsRegistered()) GTEST_SKIP() << "send/controller-sim are not registered in this fresa build";
    TempDir dir;
    const fs::path prog = dir / "p.nc";
    std::ofstream(prog) << program(40); // line 1 comment, 2 modes, 3 feed, 4.. moves
    BackgroundSim sim({"--pty", "--speedup", "500"});
    ASSERT_EQ(sim.firstLine().rfind("pty ", 0), 0u) << sim.firstLine();
    const fs::path log = dir / "r.joblog";
    // The program has no rapid to take a safe height from: the operator gives one.
    const RunResult r = run("send " + q(prog) + " --port " + sim.firstLine().substr(4) +
                            " --from-line 30 --resume-safe-z 5 --log " + q(log));
    EXPECT_EQ(r.exitCode, 0) << r.output;
    EXPECT_NE(r.output.find("resuming " + prog.string() + " at line 30"), std::string::npos) << r.output;
    const auto s = fresa::machine::readJobLog(log.string());
    EXPECT_EQ(s.endState.value_or(""), "Finished");
    // Lines 30..44 (14 moves and M5) after the preamble; the preamble is numbered 29.
    EXPECT_EQ(s.lastAcknowledgedSourceLine, 44);
    std::ifstream in(log);
    std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    EXPECT_NE(text.find("\"text\":\"G0Z5\""), std::string::npos);
    EXPECT_EQ(text.find("\"line\":4,"), std::string::npos) << "line 4 was sent again";
    EXPECT_NE(text.find("\"line\":30,"), std::string::npos);
}

TEST(MachineCli, RefusesWhatTheMachineCannotRun)
{
    if (!sendIsRegistered()) GTEST_SKIP() << "send/controller-sim are not registered in this fresa build";
    TempDir dir;
    const fs::path prog = dir / "p.nc";
    std::ofstream(prog) << program(5);
    // The Stepcraft is driven by UCCNC: send points to the job folder instead.
    RunResult r = run("send " + q(prog) + " --port /dev/pts/999 --machine stepcraft-2840-4th-axis");
    EXPECT_EQ(r.exitCode, 2) << r.output;
    EXPECT_NE(r.output.find("UCCNC"), std::string::npos) << r.output;
    EXPECT_NE(r.output.find("setup-sheet.html"), std::string::npos) << r.output;
    // A program posted for UCCNC is refused before connecting.
    const fs::path tap = dir / "01-side.tap";
    std::ofstream(tap) << "(Program: 01-side.tap)\n(Fresa G-code for UCCNC, mm and degrees)\nG21\nG0 Z5\nM30\n";
    r = run("send " + q(tap) + " --port /dev/pts/999");
    EXPECT_EQ(r.exitCode, 1) << r.output;
    EXPECT_NE(r.output.find("--post grblhal"), std::string::npos) << r.output;
    // A program wider than the machine's travel (600 mm in X) never starts.
    const fs::path wide = dir / "wide.nc";
    std::ofstream(wide) << "G21 G90\nG0 Z5\nG0 X-400\nG1 X300 F1000\n";
    r = run("send " + q(wide) + " --port /dev/pts/999");
    EXPECT_EQ(r.exitCode, 1) << r.output;
    EXPECT_NE(r.output.find("X spans 700 mm"), std::string::npos) << r.output;
    EXPECT_NE(r.output.find("wide.nc:4:"), std::string::npos) << r.output;
}

TEST(MachineCli, CheckFirstCutsOnlyAfterACleanCheck)
{
    if (!sendIsRegistered()) GTEST_SKIP() << "send/controller-sim are not registered in this fresa build";
    TempDir dir;
    const fs::path bad = dir / "bad.nc", good = dir / "good.nc";
    std::ofstream(bad) << "G21 G90\nG0 Z5\nG1 F3000\nG1 X1\nG5 X2\nG1 Y3\nM5\n";
    std::ofstream(good) << program(20);
    BackgroundSim sim({"--pty", "--speedup", "500"});
    ASSERT_EQ(sim.firstLine().rfind("pty ", 0), 0u) << sim.firstLine();
    const std::string port = sim.firstLine().substr(4);
    RunResult r = run("send " + q(bad) + " --port " + port + " --check-first --log " + q(dir / "b.joblog"));
    EXPECT_EQ(r.exitCode, 1) << r.output;
    EXPECT_NE(r.output.find("line 5 'G5X2'"), std::string::npos) << r.output;
    EXPECT_NE(r.output.find("nothing was cut"), std::string::npos) << r.output;
    std::this_thread::sleep_for(50ms);
    r = run("send " + q(good) + " --port " + port + " --check-first --log " + q(dir / "g.joblog"));
    EXPECT_EQ(r.exitCode, 0) << r.output;
    EXPECT_NE(r.output.find("check passed: sending for real"), std::string::npos) << r.output;
    const auto s = fresa::machine::readJobLog((dir / "g.joblog").string());
    EXPECT_EQ(s.jobs, 2u); // the check pass, then the real one
    EXPECT_EQ(s.endState.value_or(""), "Finished");
}
