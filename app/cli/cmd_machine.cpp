// SPDX-License-Identifier: GPL-3.0-or-later
// `fresa send` (stream a G-code file to a GRBL/grblHAL controller) and
// `fresa controller-sim` (the simulated controller on a pty or a loopback TCP port).
#include "cli/cmd_machine.hpp"

#include "cli/args.hpp"
#include "fresa/core/progress.hpp"
#include "fresa/gcode/parser.hpp"
#include "fresa/gcode/time_estimate.hpp"
#include "fresa/machine/grbl_streamer.hpp"
#include "fresa/machine/job_log.hpp"
#include "fresa/machine/preflight.hpp"
#include "fresa/machine/profile.hpp"
#include "fresa/machine/pty_transport.hpp"
#include "fresa/machine/resume.hpp"
#include "fresa/machine/sim_server.hpp"
#include "fresa/machine/stream_program.hpp"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <poll.h>
#include <sstream>
#include <sys/stat.h>
#include <thread>
#include <unistd.h>

namespace fresa::cli {

namespace {

using namespace std::chrono_literals;
namespace m = fresa::machine;

volatile std::sig_atomic_t gSignals = 0;
extern "C" void onStopSignal(int) { gSignals = gSignals + 1; }

/// Installs the handler for SIGINT (and SIGTERM) for its lifetime; restores the old ones.
class SignalGuard {
public:
    explicit SignalGuard(bool term)
    {
        gSignals = 0;
        struct sigaction sa {};
        sa.sa_handler = &onStopSignal;
        sigemptyset(&sa.sa_mask);
        sigaction(SIGINT, &sa, &oldInt_);
        if (term) {
            sigaction(SIGTERM, &sa, &oldTerm_);
            term_ = true;
        }
    }
    ~SignalGuard()
    {
        sigaction(SIGINT, &oldInt_, nullptr);
        if (term_) sigaction(SIGTERM, &oldTerm_, nullptr);
    }

private:
    struct sigaction oldInt_ {};
    struct sigaction oldTerm_ {};
    bool term_ = false;
};

struct SendParams {
    std::string port;
    std::string tcp;
    int baud = m::kDefaultBaud;
    std::string dialect = "auto";
    bool check = false;
    bool checkFirst = false;
    int fromLine = 0;
    std::string machine = "generic-grblhal-4axis";
    std::string log;     ///< "" = <first FILE stem>.joblog in the current directory
    double timeout = 10; ///< s without a byte from the controller while a reply is due
};

const core::ParamTable<SendParams>& sendTable()
{
    static const core::ParamTable<SendParams> t{
        {"port", &SendParams::port, "the controller: a serial device (see fresa ports), a pty path, or tcp:HOST:PORT"},
        {"tcp", &SendParams::tcp, "the controller on the network, HOST:PORT (the same as --port tcp:HOST:PORT)"},
        {"baud", &SendParams::baud, "bit/s", 1200, 4000000, "serial baud rate (8N1, no flow control; ignored for ptys)"},
        {"dialect", &SendParams::dialect,
         "the controller's firmware: auto (from its welcome line), grblhal or grbl; sets the RX buffer size "
         "(1024 or 128 bytes) when $I does not report it",
         {"auto", "grblhal", "grbl"}},
        {"check", &SendParams::check,
         "run the files through the controller's $C check mode, report every error line, and stop (no cutting)"},
        {"check-first", &SendParams::checkFirst,
         "run the files through $C check mode first; cut only when no line was rejected"},
        {"from-line", &SendParams::fromLine, "", 0, 100000000,
         "resume the first FILE at this source line, with the modal state and position rebuilt (0 = from the start)"},
        {"machine", &SendParams::machine,
         "machine profile the programs are checked against before sending (travel, A limits; resources/machines)"},
        {"log", &SendParams::log, "job log path (JSON Lines; default <first FILE>.joblog in the current directory)"},
        {"timeout", &SendParams::timeout, "s", 0.5, 3600,
         "declare the link dead after this long without a byte from the controller"},
    };
    return t;
}

struct SimParams {
    bool pty = false;
    std::string tcp;    ///< "" = no TCP; "PORT" or "127.0.0.1:PORT"
    int buffer = 0;     ///< 0 = the firmware's default
    bool grblhal = false;
    double speedup = 1;
};

const core::ParamTable<SimParams>& simTable()
{
    static const core::ParamTable<SimParams> t{
        {"pty", &SimParams::pty, "serve on a pseudo-terminal (the default)"},
        {"tcp", &SimParams::tcp, "serve on TCP 127.0.0.1:PORT instead (PORT or 127.0.0.1:PORT; 0 = any free port)"},
        {"buffer", &SimParams::buffer, "bytes", 0, 65536, "serial RX buffer size (0 = 128 for GRBL, 1024 for grblHAL)"},
        {"grblhal", &SimParams::grblhal, "behave like grblHAL instead of GRBL 1.1h"},
        {"speedup", &SimParams::speedup, "", 0.01, 1e6, "run the simulated motion this many times faster"},
    };
    return t;
}

std::string readFile(const std::string& path)
{
    std::ifstream in(path, std::ios::binary);
    if (!in) throw core::InputError(path, "cannot open the G-code file");
    std::ostringstream ss;
    ss << in.rdbuf();
    if (in.bad()) throw core::InputError(path, "cannot read the G-code file");
    return ss.str();
}

std::string lineText(const m::JobError& e)
{
    return "line " + std::to_string(e.sourceLine) + " '" + e.text + "': " + e.message; // message has "error:N (...)"
}

/// Connects: waits for the banner (a board that resets on open prints it), else asks for
/// one with a soft reset, then reads $I.
m::ControllerInfo handshake(m::GrblStreamer& s, const m::Transport& link)
{
    if (!s.awaitWelcome(2500ms)) {
        s.sendRealtime(m::Realtime::SoftReset);
        if (!s.awaitWelcome(2500ms))
            throw core::Error("no GRBL/grblHAL welcome from " + link.describe() +
                              " within 5 s (wrong port or baud rate? is the controller powered?)");
    }
    return s.identify(5s);
}

} // namespace

const std::vector<core::ParamInfo>& sendParams()
{
    static const auto p = [] {
        auto all = sendTable().infos();
        const auto resume = m::resumeParamTable().infos();
        all.insert(all.end(), resume.begin(), resume.end());
        return all;
    }();
    return p;
}

const std::vector<core::ParamInfo>& controllerSimParams()
{
    static const auto p = simTable().infos();
    return p;
}

namespace {

/// One program to send, read and checked before connecting.
struct SendFile {
    std::string path;
    std::string text;
    std::vector<m::StreamLine> lines;
    std::vector<std::string> header;      ///< the leading comment lines (setup sheet summary)
    std::vector<double> secondsAfterLine; ///< [source line] -> estimated seconds of the lines after it
    gcode::InterpretResult moves;
    std::size_t preamble = 0;             ///< resume preamble lines at the front of `lines`
};

/// The operator's answer at a prompt: true = go on. Reads one line from stdin; EOF or
/// "stop" (any case) = stop. Prompts go to stderr, which stays free of the bar.
bool askOperator(const std::string& question)
{
    std::fprintf(stderr, "%s [Enter = continue, 'stop' = stop] ", question.c_str());
    std::fflush(stderr);
    std::string answer;
    int c = 0;
    while ((c = std::fgetc(stdin)) != EOF && c != '\n') answer.push_back(static_cast<char>(c));
    if (c == EOF && answer.empty()) {
        std::fprintf(stderr, "\n(no operator input: stdin is closed)\n");
        return false;
    }
    for (auto& ch : answer) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
    return answer.find("stop") == std::string::npos;
}

std::string duration(double s)
{
    const long t = std::lround(std::max(0.0, s));
    char buf[64];
    if (t >= 3600)
        std::snprintf(buf, sizeof buf, "%ld h %02ld min", t / 3600, (t / 60) % 60);
    else
        std::snprintf(buf, sizeof buf, "%ld min %02ld s", t / 60, t % 60);
    return buf;
}

std::string positionText(const m::MachineStatus& st)
{
    const auto& w = st.wpos ? st.wpos : st.mpos;
    if (!w) return "";
    static constexpr const char* kNames[] = {"X", "Y", "Z", "A", "B", "C"};
    std::string out = st.wpos ? " W" : " M";
    for (int i = 0; i < w->count && i < 4; ++i) {
        char buf[48];
        std::snprintf(buf, sizeof buf, " %s%.3f", kNames[i], (*w)[i]);
        out += buf;
    }
    return out;
}


/// `controllerDecides`: for a $C check, the program errors Fresa's interpreter finds are
/// only warnings; the controller's check is the authority on what it accepts.
SendFile loadSendFile(const std::string& path, const m::MachineProfile& profile, bool controllerDecides)
{
    SendFile f;
    f.path = path;
    f.text = readFile(path);
    // Programs written for another controller are refused before anything is sent.
    m::StreamProgram sp = m::readStreamProgram(f.text, path);
    f.lines = std::move(sp.lines);
    f.header = std::move(sp.header);
    f.moves = gcode::interpret(gcode::parse(f.text, path), {});
    if (controllerDecides) {
        for (const auto& e : f.moves.errors)
            std::fprintf(stderr, "note: %s:%d: %s (the controller's check decides)\n", path.c_str(), e.line,
                         e.message.c_str());
        f.moves.errors.clear();
    }
    const m::PreflightReport pre = m::preflight(f.moves, profile);
    for (const auto& w : pre.findings)
        if (w.severity == m::PreflightFinding::Severity::Warn)
            std::fprintf(stderr, "warning: %s:%d: %s\n", path.c_str(), w.line, w.message.c_str());
    if (!pre.fits())
        throw core::InputError(path, "does not fit " + profile.name + ":\n" + pre.refusalText(path));
    // Remaining time per source line, from the motion planner (gcode/time_estimate.hpp).
    const gcode::TimeEstimate est = gcode::estimateTime(f.moves.moves, m::motionLimits(profile));
    std::int64_t lastLine = f.lines.back().sourceLine;
    f.secondsAfterLine.assign(static_cast<std::size_t>(lastLine) + 2, 0.0);
    for (std::size_t i = 0; i < f.moves.moves.size(); ++i) {
        const auto l = static_cast<std::size_t>(std::clamp<std::int64_t>(f.moves.moves[i].line, 0, lastLine + 1));
        f.secondsAfterLine[l - (l > 0 ? 1 : 0)] += est.moveSeconds[i];
    }
    for (std::size_t i = f.secondsAfterLine.size() - 1; i-- > 0;) f.secondsAfterLine[i] += f.secondsAfterLine[i + 1];
    return f;
}

} // namespace

int runSend(const std::vector<std::string>& words, const GuiLauncher&)
{
    const ParsedArgs args = parseArgs(words, sendParams());
    SendParams p;
    m::ResumeParams rp;
    ParsedArgs rest;
    rest.flags = applyFlags(sendTable(), p, args);
    applyFlags(m::resumeParamTable(), rp, rest);
    if (args.positional.empty())
        throw core::UsageError("expected one or more G-code files; usage: fresa send FILE... --port SPEC");
    if (!p.tcp.empty()) {
        if (!p.port.empty()) throw core::UsageError("give either --port or --tcp, not both");
        p.port = "tcp:" + p.tcp;
    }
    if (p.port.empty())
        throw core::UsageError("--port is required (a serial device, a pty path or tcp:HOST:PORT), or --tcp HOST:PORT");
    if (p.check && p.checkFirst) throw core::UsageError("give either --check or --check-first, not both");
    if (p.check && p.fromLine > 0) throw core::UsageError("--check runs whole files; leave out --from-line");

    // The machine: Fresa streams only to GRBL-family controllers over a serial link.
    const m::MachineProfile profile = m::loadProfileByName(p.machine, m::resourcesDir());
    if (profile.controller == "uccnc" || profile.controller == "linuxcnc")
        throw core::UsageError(
            profile.name + " is driven by " + (profile.controller == "uccnc" ? "UCCNC" : "LinuxCNC") +
            ", which runs programs itself: fresa send streams to GRBL/grblHAL controllers only. Load the job "
            "folder's programs (made with fresa job ... --machine " + profile.name +
            ") in that software and follow setup-sheet.html; or pass --machine with a GRBL profile");

    // Every file is read and checked before connecting: nothing starts that cannot finish.
    std::vector<SendFile> files;
    for (const auto& path : args.positional) files.push_back(loadSendFile(path, profile, p.check || p.checkFirst));
    if (p.fromLine > 0) {
        SendFile& f = files.front();
        const m::ResumePlan plan = m::planResume(f.text, f.path, p.fromLine, rp);
        f.lines = plan.lines;
        f.preamble = plan.preambleLines;
        std::fprintf(stderr, "resuming %s at line %lld:\n", f.path.c_str(), static_cast<long long>(plan.resumeLine));
        for (const auto& n : plan.notes) std::fprintf(stderr, "  - %s\n", n.c_str());
    }
    const std::string logPath =
        p.log.empty() ? std::filesystem::path(files.front().path).filename().replace_extension(".joblog").string()
                      : p.log;

    std::unique_ptr<m::Transport> link = m::openTransport(p.port, p.baud);
    m::StreamerParams sp;
    sp.linkTimeoutMs = static_cast<int>(p.timeout * 1000.0);
    const auto made = std::chrono::steady_clock::now(); // the streamer's log times count from here
    m::GrblStreamer streamer(*link, sp);
    const m::ControllerInfo info = handshake(streamer, *link);
    const bool hal = info.firmware == m::Firmware::GrblHal;
    if (p.dialect != "auto" && (p.dialect == "grblhal") != hal)
        std::fprintf(stderr, "warning: --dialect %s, but the controller says it is %s\n", p.dialect.c_str(),
                     hal ? "grblHAL" : "GRBL");
    if (!info.rxBufferSize && p.dialect == "grblhal") streamer.setRxBufferSize(1024);
    std::fprintf(stderr, "connected to %s: %s %s, %d-byte RX buffer%s%s\n", link->describe().c_str(),
                 hal ? "grblHAL" : "GRBL", info.version.c_str(), streamer.rxBufferSize(),
                 info.axisLetters.empty() ? "" : ", axes ", info.axisLetters.c_str());

    // Check again with what the controller knows: its axes, work offset and travel.
    m::ControllerFacts facts;
    facts.axisLetters = info.axisLetters;
    m::readTravelSettings(streamer.runCommand("$$", 5s).responses, facts);
    {
        // One status report for the work offset (GRBL sends WCO in the first report after a
        // reset and then every 10 to 30 reports).
        const auto reports = streamer.machineStatus().reports;
        streamer.sendRealtime(m::Realtime::StatusQuery);
        const auto until = std::chrono::steady_clock::now() + 1000ms;
        while (streamer.machineStatus().reports == reports && std::chrono::steady_clock::now() < until)
            streamer.poll();
    }
    facts.workOffset = streamer.machineStatus().wco;
    if (facts.softLimits && !facts.workOffset)
        std::fprintf(stderr, "note: the controller did not report its work offset: the soft-limit check of the "
                             "programs against its travel is skipped\n");
    for (const SendFile& f : files) {
        const m::PreflightReport pre = m::preflight(f.moves, profile, facts);
        if (!pre.fits())
            throw core::InputError(f.path, "does not fit the connected machine:\n" + pre.refusalText(f.path));
    }

    m::JobLogOptions lo;
    lo.firmware = info.firmware;
    lo.syncEvery = 64;
    m::JobLog log(logPath, lo);
    streamer.setLogCallback([&](const m::LogEvent& e) { log.record(e); });
    SignalGuard signals(false);
    core::TerminalProgress progress;

    std::size_t checkErrors = 0;
    std::string firstCheckError;
    // One pass over every file: checking ($C) or cutting. Returns false when it stopped.
    const auto pass = [&](bool checking) -> bool {
        for (std::size_t k = 0; k < files.size(); ++k) {
            const SendFile& f = files[k];
            if (!checking && k > 0) {
                std::fprintf(stderr, "\nnext program %zu of %zu: %s\n", k + 1, files.size(), f.path.c_str());
                for (const auto& h : f.header) std::fprintf(stderr, "  %s\n", h.c_str());
                if (!askOperator("mount and zero as above, then start " + f.path + "?")) {
                    std::printf("stopped before %s; %zu of %zu programs sent\n", f.path.c_str(), k, files.size());
                    return false;
                }
            }
            log.begin(std::filesystem::path(f.path).filename().string(), f.lines.size(), link->describe());
            streamer.startJob(f.lines);
            const auto start = std::chrono::steady_clock::now();
            const std::string stage = (checking ? "checking " : "sending ") + f.path + " ";
            bool stopRequested = false;
            auto stopDeadline = std::chrono::steady_clock::time_point::max();
            m::StreamState end = m::StreamState::Idle;
            try {
                while (streamer.poll()) {
                    const auto& st = streamer.stats();
                    const auto line = static_cast<std::size_t>(std::max<std::int64_t>(st.lastAcknowledgedSourceLine, 0));
                    const double left = line < f.secondsAfterLine.size() ? f.secondsAfterLine[line] : 0.0;
                    progress.report(static_cast<double>(st.acknowledged) / static_cast<double>(f.lines.size()),
                                    stage + std::to_string(st.acknowledged) + "/" + std::to_string(f.lines.size()) +
                                        ", line " + std::to_string(st.lastAcknowledgedSourceLine) +
                                        positionText(streamer.machineStatus()) +
                                        (checking ? std::string() : ", ETA " + duration(left)));
                    if (streamer.heldByController() && !stopRequested) {
                        // An M0 in the program: a manual tool change. The operator goes on.
                        progress.finish();
                        std::int64_t m0 = 0;
                        for (const auto& l : f.lines)
                            if (l.sourceLine <= st.lastAcknowledgedSourceLine && m::isProgramPause(l.text))
                                m0 = l.sourceLine;
                        const std::string msg = m::pauseMessage(f.text, m0);
                        std::fprintf(stderr, "\nprogram paused (M0, line %lld)%s%s\n", static_cast<long long>(m0),
                                     msg.empty() ? "" : ": ", msg.c_str());
                        if (askOperator("continue " + f.path + "?"))
                            streamer.resume();
                        else
                            gSignals = 1; // stop as for Ctrl-C
                    }
                    if (gSignals > 0 && !stopRequested) {
                        stopRequested = true; // Ctrl-C: feed hold, then a soft reset once held
                        streamer.stop();
                        stopDeadline = std::chrono::steady_clock::now() + 5s;
                    }
                    if ((gSignals > 1 || std::chrono::steady_clock::now() > stopDeadline) &&
                        streamer.state() == m::StreamState::Stopping) {
                        streamer.sendRealtime(m::Realtime::SoftReset); // a second Ctrl-C, or no hold in 5 s
                        break;
                    }
                }
                end = streamer.state();
            } catch (const m::DisconnectedError& e) {
                progress.finish();
                log.end(m::StreamState::Disconnected, streamer.stats(), std::chrono::steady_clock::now() - made);
                throw core::Error(std::string(e.what()) + "\nafter reconnecting, resume with: fresa send " + f.path +
                                  " --from-line " + std::to_string(e.lastAcknowledgedSourceLine() + 1) + " --port " +
                                  p.port + " (check the tool and the work zero first; add the later files after it)");
            }
            progress.finish();
            const m::JobStats& st = streamer.stats();
            log.end(end, st, std::chrono::steady_clock::now() - made);
            const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
            if (checking) {
                for (const auto& e : st.errors) std::printf("%s: %s\n", f.path.c_str(), lineText(e).c_str());
                if (!st.errors.empty() && checkErrors == 0) firstCheckError = f.path + " " + lineText(st.errors.front());
                checkErrors += st.errors.size();
                if (end != m::StreamState::Finished && st.errors.empty())
                    throw core::Error("check of " + f.path + " stopped: " + st.message);
                if (st.errors.empty())
                    std::printf("checked %s: %zu lines, no errors (%.1f s)\n", f.path.c_str(), f.lines.size(), secs);
                continue;
            }
            switch (end) {
            case m::StreamState::Finished:
                std::printf("sent %s: %zu lines acknowledged in %.1f s; log %s\n", f.path.c_str(), st.acknowledged,
                            secs, logPath.c_str());
                break;
            case m::StreamState::Stopped:
            case m::StreamState::Stopping:
                throw core::Error("stopped; last acknowledged line " + std::to_string(st.lastAcknowledgedSourceLine) +
                                  " of " + f.path + "; resume with --from-line " +
                                  std::to_string(st.lastAcknowledgedSourceLine + 1) + "; log " + logPath);
            case m::StreamState::Error:
                if (!st.errors.empty())
                    throw core::InputError(f.path, "controller rejected " + lineText(st.errors.front()));
                throw core::Error(st.message);
            default:
                throw core::Error((st.message.empty() ? std::string("streaming ended in state ") +
                                                            std::string(m::streamStateName(end))
                                                      : st.message) +
                                  "; log " + logPath);
            }
        }
        return true;
    };

    if (p.check || p.checkFirst) {
        // $C answers each line without moving and reports "Check"; collect every error.
        m::StreamerParams cp = sp;
        cp.stopOnError = false;
        cp.holdOnError = false;
        cp.waitForIdle = false;
        streamer.setParams(cp);
        const m::CommandResult on = streamer.runCommand("$C", 5s);
        if (!on.ok)
            throw core::Error("the controller refused check mode ($C): error:" + std::to_string(on.errorCode) + " " +
                              m::describeError(on.errorCode, info.firmware));
        pass(true);
        const int welcomes = streamer.welcomeCount();
        try {
            streamer.runCommand("$C", 5s); // leave check mode (GRBL soft-resets)
        } catch (const core::Error&) {
        }
        if (checkErrors > 0)
            throw core::InputError(files.front().path,
                                   std::to_string(checkErrors) + " line" + (checkErrors > 1 ? "s" : "") +
                                       " rejected by the controller's check" +
                                       (p.checkFirst ? "; nothing was cut" : "") + ", first " + firstCheckError);
        if (p.check) return Success;
        if (streamer.welcomeCount() == welcomes)
            streamer.awaitWelcome(2500ms); // the reset that ends check mode prints the banner
        streamer.setParams(sp);
        std::fprintf(stderr, "check passed: sending for real\n");
    }
    pass(false);
    return Success;
}

int runControllerSim(const std::vector<std::string>& words, const GuiLauncher&)
{
    const ParsedArgs args = parseArgs(words, controllerSimParams());
    SimParams p;
    applyFlags(simTable(), p, args);
    if (!args.positional.empty()) throw core::UsageError("fresa controller-sim takes no positional arguments");
    m::SimServerOptions o;
    if (!p.tcp.empty()) {
        if (p.pty) throw core::UsageError("give either --pty or --tcp, not both");
        std::string portText = p.tcp;
        if (const auto colon = portText.rfind(':'); colon != std::string::npos) {
            const std::string host = portText.substr(0, colon);
            if (host != "127.0.0.1" && host != "localhost")
                throw core::UsageError("--tcp: the simulator listens on 127.0.0.1 only, not '" + host + "'");
            portText = portText.substr(colon + 1);
        }
        int port = -1;
        const auto [end, ec] = std::from_chars(portText.data(), portText.data() + portText.size(), port);
        if (portText.empty() || ec != std::errc{} || end != portText.data() + portText.size() || port < 0 ||
            port > 65535)
            throw core::UsageError("--tcp: expected a port number in 0..65535, got '" + p.tcp + "'");
        o.link = m::SimServerOptions::Link::Tcp;
        o.tcpPort = port;
    }
    if (p.buffer != 0 && p.buffer < 16) throw core::UsageError("--buffer: at least 16 bytes (GRBL has 128)");
    o.controller.grblHal = p.grblhal;
    o.controller.rxBufferSize = p.buffer != 0 ? p.buffer : (p.grblhal ? 1024 : 128);
    if (p.grblhal) {
        o.controller.plannerBlocks = 35;
        o.controller.maxLineLength = 256;
    }
    o.controller.speedup = p.speedup;

    SignalGuard signals(true);
    m::SimServer server(o);
    std::printf("%s\n", server.describe().c_str());
    std::fflush(stdout);
    std::fprintf(stderr, "simulated %s controller, %d-byte RX buffer; connect with: fresa send FILE --port %s\n",
                 p.grblhal ? "grblHAL" : "GRBL 1.1h", o.controller.rxBufferSize, server.portSpec().c_str());

    // Serve until a signal, or until stdin ends (the parent closed our input) unless stdin
    // is /dev/null (started in the background by a shell), which ends at once.
    bool watchStdin = true;
    struct stat in {}, null {};
    if (::fstat(0, &in) != 0 || (::stat("/dev/null", &null) == 0 && S_ISCHR(in.st_mode) && in.st_rdev == null.st_rdev))
        watchStdin = false;
    while (gSignals == 0) {
        if (!watchStdin) {
            std::this_thread::sleep_for(50ms);
            continue;
        }
        pollfd pf{0, POLLIN, 0};
        const int k = ::poll(&pf, 1, 100);
        if (k > 0) {
            char buf[256];
            const ssize_t r = ::read(0, buf, sizeof buf);
            if (r == 0 || (r < 0 && errno != EINTR && errno != EAGAIN)) break;
        }
    }
    server.stop();
    return Success;
}

} // namespace fresa::cli
