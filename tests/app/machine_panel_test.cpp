// SPDX-License-Identifier: GPL-3.0-or-later
// The Machine workspace: MachineWorker streaming to an in-process simulated controller
// (machine::SimServer over TCP loopback, run faster than real time), and the MachinePanel
// driven through its buttons: every job line acknowledged and received in order, pause and
// resume, an injected error:N reaching the panel as a prompt, a check-first run on the one
// streamer, an M0 tool-change pause, the preflight refusing a program wider than the
// machine, resume from a line, a two-program job with the prompt between programs and its
// job logs, the ETA from the time estimate, the DRO after a jog of A and a zero of A, and a
// pulled cable offering Reconnect and pre-filling the resume line.
#include "gui/machine_panel.hpp"
#include "gui/machine_worker.hpp"

#include "fresa/core/error.hpp"
#include "fresa/machine/grbl_codes.hpp"
#include "fresa/machine/job_log.hpp"
#include "fresa/machine/resume.hpp"
#include "fresa/machine/sim_server.hpp"

#include "qt_test_app.hpp"
#include "test_support.hpp"

#include <QComboBox>
#include <QCoreApplication>
#include <QElapsedTimer>
#include <QLabel>
#include <QDir>
#include <QFile>
#include <QPushButton>
#include <QTemporaryDir>
#include <QThread>
#include <QToolButton>

#include <gtest/gtest.h>

#include <functional>
#include <string>
#include <vector>

namespace fresa::app {
namespace {

namespace m = fresa::machine;
using R = m::Realtime;

/// Runs the event loop until `done` holds or `ms` pass (a guard against hangs, not a timing
/// check). Returns `done()`.
bool waitFor(const std::function<bool()>& done, int ms = 8000)
{
    QElapsedTimer t;
    t.start();
    while (!done()) {
        if (t.elapsed() > ms) return false;
        QCoreApplication::processEvents(QEventLoop::AllEvents, 5);
        QThread::msleep(2);
    }
    return true;
}

/// A grblHAL simulator on an ephemeral loopback port, motion `speedup` times faster.
m::SimServerOptions simOptions(double speedup)
{
    m::SimServerOptions o = builtInSimulator();
    o.controller.speedup = speedup;
    o.controller.wcoEvery = 1; // a WCO in every report: the work position follows a zero at once
    return o;
}

MachineLink tcpLink(const m::SimServer& server)
{
    MachineLink link;
    link.kind = MachineLink::Kind::Tcp;
    link.host = "127.0.0.1";
    link.tcpPort = server.tcpPort();
    return link;
}

/// A small 4-axis program (source lines 1..9; line 1 is a comment, so 8 job lines).
const char* const kProgram = "(fresa test: 4 axes)\n"
                             "G21 G90 G94\n"
                             "G0 X0 Y0 Z5 A0\n"
                             "G1 Z-1 F300\n"
                             "G1 X10 Y5 A90 F600\n"
                             "G1 X20 Y-5 A180\n"
                             "G1 X0 Y0 A360\n"
                             "G0 Z5\n"
                             "G0 A0\n";

/// The controller's received lines without the connection's and the panel's own commands
/// ($I, $C, G10 ...): what it got of the job.
std::vector<std::string> jobLinesReceived(const m::SimServer& server)
{
    std::vector<std::string> out;
    for (const std::string& l : server.receivedLines())
        if (!l.empty() && l.front() != '$') out.push_back(l);
    return out;
}

std::vector<std::string> texts(const std::vector<m::StreamLine>& lines)
{
    std::vector<std::string> out;
    for (const auto& l : lines) out.push_back(l.text);
    return out;
}

/// The repository's machine profiles (the test binary is not where resourcesDir() looks).
QString machinesDir() { return QString::fromStdString((test::sourceDir() / "resources" / "machines").string()); }

/// A panel connected to `server`, with the repository's profiles (generic-grblhal-4axis).
void connectPanel(MachinePanel& panel, const m::SimServer& server)
{
    panel.setProfilesDir(machinesDir());
    ASSERT_EQ(panel.machineProfileName(), QStringLiteral("generic-grblhal-4axis"));
    panel.connectTo(tcpLink(server));
    ASSERT_TRUE(waitFor([&] { return panel.isConnected() && panel.snapshot().status.wpos.has_value(); }));
}

void writeFile(const QString& path, const char* text)
{
    QFile f(path);
    ASSERT_TRUE(f.open(QIODevice::WriteOnly | QIODevice::Truncate));
    f.write(text);
}

TEST(MachineWorker, OverrideCommandsAreTheResetThenTensThenOnes)
{
    EXPECT_EQ(overrideCommands(Override::Feed, 100), (std::vector<R>{R::FeedOverrideReset}));
    std::vector<R> f137{R::FeedOverrideReset, R::FeedOverridePlus10, R::FeedOverridePlus10, R::FeedOverridePlus10};
    f137.insert(f137.end(), 7, R::FeedOverridePlus1);
    EXPECT_EQ(overrideCommands(Override::Feed, 137), f137);
    std::vector<R> s72{R::SpindleOverrideReset, R::SpindleOverrideMinus10, R::SpindleOverrideMinus10};
    s72.insert(s72.end(), 8, R::SpindleOverrideMinus1);
    EXPECT_EQ(overrideCommands(Override::Spindle, 72), s72);
    // Clamped to GRBL's 10..200 %.
    EXPECT_EQ(overrideCommands(Override::Feed, 500).size(), 1u + 10u);
    EXPECT_EQ(overrideCommands(Override::Feed, 0), overrideCommands(Override::Feed, 10));
    EXPECT_EQ(overrideCommands(Override::Feed, 10).size(), 1u + 9u);
    // Rapid: the nearest of 100, 50, 25 %.
    EXPECT_EQ(overrideCommands(Override::Rapid, 100), (std::vector<R>{R::RapidOverride100}));
    EXPECT_EQ(overrideCommands(Override::Rapid, 80), (std::vector<R>{R::RapidOverride100}));
    EXPECT_EQ(overrideCommands(Override::Rapid, 60), (std::vector<R>{R::RapidOverride50}));
    EXPECT_EQ(overrideCommands(Override::Rapid, 30), (std::vector<R>{R::RapidOverride25}));
}

TEST(MachineWorker, JogCommandIsAnIncrementalMillimetreJog)
{
    EXPECT_EQ(jogCommand(3, 15, 500), "$J=G91G21A15.000F500.000");
    EXPECT_EQ(jogCommand(0, -0.1, 1000), "$J=G91G21X-0.100F1000.000");
    EXPECT_THROW(jogCommand(4, 1, 100), core::UsageError);
    EXPECT_THROW(jogCommand(0, 0, 100), core::UsageError);
    EXPECT_THROW(jogCommand(0, 1, 0), core::UsageError);
}

TEST(MachineWorker, StreamsA4AxisProgramAndEveryLineIsAcknowledgedAndReceivedInOrder)
{
    test::qtTestApp();
    m::SimServer server(simOptions(200));
    MachineWorker worker;
    QString controller;
    bool failed = false;
    QObject::connect(&worker, &MachineWorker::connected, [&](const QString&, const QString& c) { controller = c; });
    QObject::connect(&worker, &MachineWorker::connectFailed, [&](const QString&) { failed = true; });
    worker.connectTo(tcpLink(server));
    ASSERT_TRUE(waitFor([&] { return !controller.isEmpty() || failed; }));
    ASSERT_FALSE(failed);
    EXPECT_TRUE(controller.contains(QStringLiteral("grblHAL"))) << controller.toStdString();
    EXPECT_TRUE(controller.contains(QStringLiteral("XYZA"))) << controller.toStdString();
    EXPECT_TRUE(worker.isConnected());

    const std::vector<m::StreamLine> lines = m::prepareProgram(kProgram, "test.nc");
    ASSERT_EQ(lines.size(), 8u);
    std::optional<m::StreamState> ended;
    MachineJobProgress last;
    QStringList console;
    QObject::connect(&worker, &MachineWorker::jobEnded, [&](m::StreamState s, const QString&) { ended = s; });
    QObject::connect(&worker, &MachineWorker::jobProgress, [&](const MachineJobProgress& p) { last = p; });
    QObject::connect(&worker, &MachineWorker::consoleLines, [&](const QStringList& l) { console << l; });
    worker.startJob(QStringLiteral("test.nc"), lines);
    ASSERT_TRUE(waitFor([&] { return ended.has_value(); }));
    EXPECT_EQ(*ended, m::StreamState::Finished);
    EXPECT_EQ(last.total, 8u);
    EXPECT_EQ(last.acknowledged, 8u);
    EXPECT_EQ(last.lastAcknowledgedSourceLine, 9);
    EXPECT_EQ(jobLinesReceived(server), texts(lines));
    EXPECT_EQ(server.overflowBytes(), 0u);
    // The console shows the traffic: every job line went out.
    for (const auto& l : lines) EXPECT_TRUE(console.contains(QString::fromStdString("> " + l.text))) << l.text;
    // The simulator ends where the program does: X0 Y0 Z5 A0.
    server.inspect([](const m::SimGrbl& sim) {
        const m::AxisVector p = sim.position();
        EXPECT_NEAR(p[2], 5.0, 1e-9);
        EXPECT_NEAR(p[3], 0.0, 1e-9);
    });
}

TEST(MachineWorker, ConnectsToTheBuiltInSimulator)
{
    test::qtTestApp();
    MachineWorker worker;
    QString description;
    QString error;
    std::optional<MachineSnapshot> snapshot;
    QObject::connect(&worker, &MachineWorker::connected, [&](const QString& d, const QString&) { description = d; });
    QObject::connect(&worker, &MachineWorker::connectFailed, [&](const QString& e) { error = e; });
    QObject::connect(&worker, &MachineWorker::statusChanged, [&](const MachineSnapshot& s) {
        if (s.status.mpos) snapshot = s;
    });
    MachineLink link; // the built-in simulator
    link.simulator = builtInSimulator();
    worker.connectTo(link);
    ASSERT_TRUE(waitFor([&] { return snapshot.has_value() || !error.isEmpty(); })) << error.toStdString();
    EXPECT_TRUE(error.isEmpty()) << error.toStdString();
    EXPECT_TRUE(description.contains(QStringLiteral("built-in simulator"))) << description.toStdString();
    EXPECT_EQ(snapshot->axisLetters, "XYZA");
    EXPECT_EQ(snapshot->status.mpos->count, 4);
    EXPECT_EQ(snapshot->status.state, m::MachineState::Idle);
    bool gone = false;
    QObject::connect(&worker, &MachineWorker::disconnected, [&](const QString&, qint64, const QString&, bool byUser) {
        gone = byUser;
    });
    worker.disconnectLink();
    ASSERT_TRUE(waitFor([&] { return gone; }));
    EXPECT_FALSE(worker.isConnected());
}

TEST(MachinePanel, PauseHoldsTheMachineAndResumeRunsItAgain)
{
    test::qtTestApp();
    m::SimServer server(simOptions(1)); // real time: G1 X100 F600 takes 10 s
    MachinePanel panel(/*interactive=*/false);
    panel.connectTo(tcpLink(server));
    ASSERT_TRUE(waitFor([&] { return panel.isConnected() && panel.snapshot().status.mpos.has_value(); }));
    ASSERT_TRUE(panel.setProgram(QStringLiteral("long.nc"), QStringLiteral("G21 G90\nG1 X100 F600\nG1 X0\n")).isEmpty());
    std::optional<m::StreamState> ended;
    QObject::connect(&panel, &MachinePanel::jobEnded, [&](m::StreamState s, const QString&) { ended = s; });
    panel.findChild<QPushButton*>(QStringLiteral("startJob"))->click();
    ASSERT_TRUE(waitFor([&] { return panel.snapshot().status.state == m::MachineState::Run; }));
    EXPECT_EQ(panel.snapshot().stream, m::StreamState::Running);

    panel.pauseJob();
    ASSERT_TRUE(waitFor([&] { return panel.snapshot().status.state == m::MachineState::Hold; }));
    EXPECT_EQ(panel.snapshot().stream, m::StreamState::Paused);
    EXPECT_TRUE(panel.stateText().startsWith(QStringLiteral("Hold"))) << panel.stateText().toStdString();
    server.inspect([](const m::SimGrbl& sim) { EXPECT_EQ(sim.state(), m::MachineState::Hold); });

    panel.resumeJob();
    ASSERT_TRUE(waitFor([&] { return panel.snapshot().status.state == m::MachineState::Run; }));
    EXPECT_EQ(panel.snapshot().stream, m::StreamState::Running);

    panel.stopJob(); // feed hold, then a soft reset once held
    ASSERT_TRUE(waitFor([&] { return ended.has_value(); }));
    EXPECT_EQ(*ended, m::StreamState::Stopped);
    // Stopped mid-move: the machine kept the position it reached (0 < X < 100).
    server.inspect([](const m::SimGrbl& sim) {
        EXPECT_GT(sim.position()[0], 0.0);
        EXPECT_LT(sim.position()[0], 100.0);
    });
}

TEST(MachinePanel, AnInjectedErrorReachesThePanelAsAPromptAndContinueFinishesTheJob)
{
    test::qtTestApp();
    m::SimServerOptions o = simOptions(200);
    // Received lines 1 and 2 are the connection's $I and $$; line 2 + 4 is the job's 4th
    // line (source line 5).
    o.controller.errorOnLine = 2 + 4;
    o.controller.errorCode = 20;
    m::SimServer server(o);
    MachinePanel panel(/*interactive=*/false);
    std::optional<MachineJobError> workerError;
    QString prompt;
    QObject::connect(&panel.worker(), &MachineWorker::errorPrompt, [&](const MachineJobError& e) { workerError = e; });
    QObject::connect(&panel, &MachinePanel::errorPrompted, [&](const QString& t) { prompt = t; });
    panel.connectTo(tcpLink(server));
    ASSERT_TRUE(waitFor([&] { return panel.isConnected(); }));
    ASSERT_TRUE(panel.setProgram(QStringLiteral("test.nc"), QString::fromLatin1(kProgram)).isEmpty());
    std::optional<m::StreamState> ended;
    QObject::connect(&panel, &MachinePanel::jobEnded, [&](m::StreamState s, const QString&) { ended = s; });
    panel.startJob();
    ASSERT_TRUE(waitFor([&] { return workerError.has_value(); }));
    EXPECT_EQ(workerError->code, 20);
    EXPECT_EQ(workerError->sourceLine, 5);
    EXPECT_EQ(workerError->text, "G1X10Y5A90F600");
    EXPECT_EQ(workerError->message, m::describeError(20, m::Firmware::GrblHal));
    EXPECT_EQ(panel.pendingErrorPrompt(), prompt);
    EXPECT_TRUE(prompt.contains(QStringLiteral("Line 5"))) << prompt.toStdString();
    EXPECT_TRUE(prompt.contains(QString::fromStdString(m::describeError(20, m::Firmware::GrblHal))));
    EXPECT_FALSE(ended.has_value()); // the job waits for the answer
    ASSERT_TRUE(waitFor([&] { return panel.snapshot().stream == m::StreamState::Error; }));

    panel.answerErrorPrompt(/*continueJob=*/true);
    EXPECT_TRUE(panel.pendingErrorPrompt().isEmpty());
    ASSERT_TRUE(waitFor([&] { return ended.has_value(); }));
    EXPECT_EQ(*ended, m::StreamState::Finished);
    EXPECT_EQ(panel.progress().acknowledged, 8u);
    // Nothing lost or repeated: the rejected line was received once, like every other one.
    EXPECT_EQ(jobLinesReceived(server), texts(m::prepareProgram(kProgram)));
}

TEST(MachinePanel, StopAfterAnErrorPromptEndsTheJob)
{
    test::qtTestApp();
    m::SimServerOptions o = simOptions(200);
    o.controller.errorOnLine = 2 + 2;
    m::SimServer server(o);
    MachinePanel panel(/*interactive=*/false);
    panel.connectTo(tcpLink(server));
    ASSERT_TRUE(waitFor([&] { return panel.isConnected(); }));
    ASSERT_TRUE(panel.setProgram(QStringLiteral("test.nc"), QString::fromLatin1(kProgram)).isEmpty());
    std::optional<m::StreamState> ended;
    QObject::connect(&panel, &MachinePanel::jobEnded, [&](m::StreamState s, const QString&) { ended = s; });
    panel.startJob();
    ASSERT_TRUE(waitFor([&] { return !panel.pendingErrorPrompt().isEmpty(); }));
    panel.answerErrorPrompt(/*continueJob=*/false);
    ASSERT_TRUE(waitFor([&] { return ended.has_value(); }));
    EXPECT_EQ(*ended, m::StreamState::Stopped); // the streamer's stop() after error:N
    EXPECT_FALSE(panel.jobActive());
    // "From line" is pre-filled with the line after the last acknowledged one.
    EXPECT_GE(panel.progress().lastAcknowledgedSourceLine, 3);
    EXPECT_EQ(panel.resumeLine(), panel.progress().lastAcknowledgedSourceLine + 1);
    EXPECT_EQ(panel.resumeProgram(), 0);
    // The lines already in the controller's buffer were answered; the rest were never sent.
    EXPECT_EQ(panel.progress().sent, panel.progress().acknowledged);
    EXPECT_EQ(jobLinesReceived(server).size(), panel.progress().sent);
    // Stop reset the controller (the soft reset after the hold): it is ready for a new job.
    ASSERT_TRUE(waitFor([&] { return panel.snapshot().status.state == m::MachineState::Idle; }));
    EXPECT_TRUE(panel.findChild<QPushButton*>(QStringLiteral("startJob"))->isEnabled());
}

TEST(MachinePanel, AnAlarmEndsTheJobAndShowsItsTextAndWhatToDo)
{
    test::qtTestApp();
    m::SimServerOptions o = simOptions(1);
    o.controller.alarmAt = std::chrono::milliseconds(400); // simulated time, mid-move
    o.controller.alarmCode = 1;
    m::SimServer server(o);
    MachinePanel panel(/*interactive=*/false);
    std::optional<m::StreamState> ended;
    QString alarm;
    QObject::connect(&panel, &MachinePanel::jobEnded, [&](m::StreamState s, const QString&) { ended = s; });
    QObject::connect(&panel, &MachinePanel::alarmShown, [&](const QString& t) { alarm = t; });
    panel.connectTo(tcpLink(server));
    ASSERT_TRUE(waitFor([&] { return panel.isConnected(); }));
    ASSERT_TRUE(panel.setProgram(QStringLiteral("long.nc"), QStringLiteral("G21 G90\nG1 X100 F600\nG1 X0\n")).isEmpty());
    panel.startJob();
    ASSERT_TRUE(waitFor([&] { return ended.has_value(); }));
    EXPECT_EQ(*ended, m::StreamState::Alarm);
    EXPECT_EQ(alarm, panel.lastAlarm());
    EXPECT_TRUE(alarm.contains(QString::fromStdString(m::describeAlarm(1, m::Firmware::GrblHal)))) << alarm.toStdString();
    EXPECT_FALSE(panel.jobActive());
}

TEST(MachinePanel, CheckFirstRunsTheJobThroughCheckModeThenStreamsIt)
{
    test::qtTestApp();
    m::SimServer server(simOptions(200));
    MachinePanel panel(/*interactive=*/false);
    panel.connectTo(tcpLink(server));
    ASSERT_TRUE(waitFor([&] { return panel.isConnected(); }));
    ASSERT_TRUE(panel.setProgram(QStringLiteral("test.nc"), QString::fromLatin1(kProgram)).isEmpty());
    std::optional<QStringList> checkErrors;
    std::optional<m::StreamState> ended;
    bool completed = false;
    QObject::connect(&panel, &MachinePanel::checkEnded, [&](const QStringList& e) { checkErrors = e; });
    QObject::connect(&panel, &MachinePanel::jobEnded, [&](m::StreamState s, const QString&) { ended = s; });
    QObject::connect(&panel, &MachinePanel::jobCompleted, [&] { completed = true; });
    panel.setCheckFirst(true);
    panel.startJob();
    ASSERT_TRUE(waitFor([&] { return completed; }));
    ASSERT_TRUE(checkErrors.has_value());
    EXPECT_TRUE(checkErrors->isEmpty());
    EXPECT_EQ(*ended, m::StreamState::Finished);
    // The controller got the job twice: once in check mode ($C on, $C off around it), once for real.
    std::vector<std::string> twice = texts(m::prepareProgram(kProgram));
    const std::vector<std::string> once = twice;
    twice.insert(twice.end(), once.begin(), once.end());
    EXPECT_EQ(jobLinesReceived(server), twice);
    const std::vector<std::string> all = server.receivedLines();
    EXPECT_EQ(std::count(all.begin(), all.end(), std::string("$C")), 2);
    server.inspect([](const m::SimGrbl& sim) { EXPECT_EQ(sim.state(), m::MachineState::Idle); }); // not in check mode
    // Check and cut ran on the connection's one streamer (setParams in between).
    EXPECT_EQ(panel.worker().streamersCreated(), 1);
}


/// A tool change in the middle: the (MSG, ...) comment says what to do at the M0 (line 6).
const char* const kToolChange = "(fresa test: tool change)\n"
                                "G21 G90 G94\n"
                                "G0 X0 Y0 Z5 A0\n"
                                "G1 X10 F600\n"
                                "(MSG, Change to T2: 3 mm ball nose)\n"
                                "M0\n"
                                "G1 X20 A90\n"
                                "G0 Z5\n";

TEST(MachinePanel, AnM0PausePromptsForTheToolChangeAndContinueFinishesWithEveryLineOnce)
{
    test::qtTestApp();
    m::SimServer server(simOptions(50));
    MachinePanel panel(/*interactive=*/false);
    connectPanel(panel, server);
    ASSERT_TRUE(panel.setProgram(QStringLiteral("tool.nc"), QString::fromLatin1(kToolChange)).isEmpty());
    QString prompt;
    bool completed = false;
    QObject::connect(&panel, &MachinePanel::pausePrompted, [&](const QString& t) { prompt = t; });
    QObject::connect(&panel, &MachinePanel::jobCompleted, [&] { completed = true; });
    panel.startJob();
    ASSERT_TRUE(waitFor([&] { return !prompt.isEmpty() || completed; }));
    ASSERT_FALSE(completed) << "the job did not stop at the M0";
    EXPECT_EQ(prompt, panel.pendingPausePrompt());
    EXPECT_TRUE(prompt.contains(QStringLiteral("line 6"))) << prompt.toStdString();
    EXPECT_TRUE(prompt.contains(QStringLiteral("Change to T2: 3 mm ball nose"))) << prompt.toStdString();
    EXPECT_TRUE(prompt.contains(QStringLiteral("Change the tool, then Continue"))) << prompt.toStdString();
    server.inspect([](const m::SimGrbl& sim) { EXPECT_EQ(sim.state(), m::MachineState::Hold); });
    EXPECT_TRUE(panel.jobActive());
    // The hold lasts: nothing finishes while the operator changes the tool.
    waitFor([] { return false; }, 300);
    EXPECT_FALSE(completed);

    panel.answerPausePrompt(/*continueJob=*/true);
    EXPECT_TRUE(panel.pendingPausePrompt().isEmpty());
    ASSERT_TRUE(waitFor([&] { return completed; }));
    EXPECT_EQ(panel.progress().acknowledged, 6u);
    EXPECT_EQ(jobLinesReceived(server), texts(m::prepareProgram(kToolChange)));
    server.inspect([](const m::SimGrbl& sim) { EXPECT_NEAR(sim.position()[0], 20.0, 1e-9); });
}

TEST(MachinePanel, PreflightRefusesAProgramWiderThanTheMachinesXTravelAndSendsNothing)
{
    test::qtTestApp();
    m::SimServer server(simOptions(200));
    MachinePanel panel(/*interactive=*/false);
    connectPanel(panel, server);
    // generic-grblhal-4axis: 600 mm of X travel; this program spans 700 mm.
    ASSERT_TRUE(panel.setProgram(QStringLiteral("wide.nc"),
                                 QStringLiteral("G21 G90\nG0 X-350 Y0 Z5\nG1 X350 F1000\nG0 Z10\n"))
                    .isEmpty());
    QString refused;
    bool started = false;
    QObject::connect(&panel, &MachinePanel::preflightRefused, [&](const QString& t) { refused = t; });
    QObject::connect(&panel.worker(), &MachineWorker::jobStarted, [&] { started = true; });
    const std::size_t before = server.receivedLines().size();
    panel.startJob();
    ASSERT_FALSE(refused.isEmpty());
    EXPECT_TRUE(refused.contains(QStringLiteral("generic-grblhal-4axis"))) << refused.toStdString();
    EXPECT_TRUE(refused.contains(QStringLiteral("wide.nc"))) << refused.toStdString();
    EXPECT_TRUE(refused.contains(QStringLiteral("X"))) << refused.toStdString();
    waitFor([] { return false; }, 200);
    EXPECT_FALSE(started);
    EXPECT_FALSE(panel.jobActive());
    EXPECT_EQ(server.receivedLines().size(), before); // not a line sent
    // The same program narrowed to 500 mm fits and streams.
    ASSERT_TRUE(panel.setProgram(QStringLiteral("narrow.nc"),
                                 QStringLiteral("G21 G90\nG0 X-250 Y0 Z5\nG1 X250 F30000\nG0 Z10\n"))
                    .isEmpty());
    refused.clear();
    panel.startJob();
    EXPECT_TRUE(refused.isEmpty()) << refused.toStdString();
    ASSERT_TRUE(waitFor([&] { return started; }));
}

TEST(MachinePanel, ResumeFromLineSendsThePreambleThenTheLinesFromThere)
{
    test::qtTestApp();
    m::SimServer server(simOptions(200));
    MachinePanel panel(/*interactive=*/false);
    connectPanel(panel, server);
    ASSERT_TRUE(panel.setProgram(QStringLiteral("test.nc"), QString::fromLatin1(kProgram)).isEmpty());
    QStringList notes;
    bool completed = false;
    QObject::connect(&panel, &MachinePanel::resumePlanned, [&](const QStringList& n) { notes = n; });
    QObject::connect(&panel, &MachinePanel::jobCompleted, [&] { completed = true; });
    panel.setResumeLine(6);
    panel.startJob();
    ASSERT_TRUE(waitFor([&] { return completed; }));
    EXPECT_FALSE(notes.isEmpty());
    const m::ResumePlan plan = m::planResume(kProgram, "test.nc", 6);
    ASSERT_GT(plan.preambleLines, 0u);
    const std::vector<std::string> got = jobLinesReceived(server);
    EXPECT_EQ(got, texts(plan.lines));
    // The tail is the program's own lines 6.. exactly.
    std::vector<std::string> tail;
    for (const auto& l : m::prepareProgram(kProgram))
        if (l.sourceLine >= 6) tail.push_back(l.text);
    ASSERT_GE(got.size(), tail.size());
    EXPECT_EQ(std::vector<std::string>(got.end() - static_cast<std::ptrdiff_t>(tail.size()), got.end()), tail);
    EXPECT_EQ(got.size(), plan.preambleLines + tail.size());
    // Done: "From line" goes back to the start.
    EXPECT_EQ(panel.resumeLine(), 0);
}

TEST(MachinePanel, ATwoProgramJobPromptsBetweenProgramsAndBothArriveInOrderWithTheirLogs)
{
    test::qtTestApp();
    QTemporaryDir dir;
    ASSERT_TRUE(dir.isValid());
    const char* first = "(setup 1 of 2: side A)\n(Mount the stock with A = 0; zero X at the left end)\n"
                        "G21 G90\nG0 X0 Y0 Z5\nG1 X10 F3000\nG0 Z5\n";
    const char* second = "(setup 2 of 2: side B)\n(Turn the part over and zero Z on the top)\n"
                         "G21 G90\nG0 X0 Y0 Z5\nG1 Y10 F3000\nG1 X5\nG0 Z5\n";
    writeFile(dir.filePath(QStringLiteral("01-side-a.nc")), first);
    writeFile(dir.filePath(QStringLiteral("02-side-b.nc")), second);
    m::SimServer server(simOptions(200));
    MachinePanel panel(/*interactive=*/false);
    connectPanel(panel, server);
    panel.setJobFolder(dir.path());
    ASSERT_EQ(panel.programCount(), 2);
    QString next;
    bool completed = false;
    int ends = 0;
    QObject::connect(&panel, &MachinePanel::nextProgramPrompted, [&](const QString& t) { next = t; });
    QObject::connect(&panel, &MachinePanel::jobCompleted, [&] { completed = true; });
    QObject::connect(&panel, &MachinePanel::jobEnded, [&](m::StreamState, const QString&) { ++ends; });
    panel.startJob();
    ASSERT_TRUE(waitFor([&] { return !next.isEmpty(); }));
    EXPECT_EQ(next, panel.pendingNextProgramPrompt());
    EXPECT_TRUE(next.contains(QStringLiteral("02-side-b.nc"))) << next.toStdString();
    EXPECT_TRUE(next.contains(QStringLiteral("Turn the part over and zero Z on the top"))) << next.toStdString();
    EXPECT_EQ(ends, 1);
    // Only the first program arrived; the second waits for the operator.
    EXPECT_EQ(jobLinesReceived(server), texts(m::prepareProgram(first)));
    EXPECT_TRUE(panel.jobActive());
    EXPECT_FALSE(completed);
    // Meanwhile the operator may jog (the jog pad is enabled between programs).
    auto* xPlus = panel.findChild<QToolButton*>(QStringLiteral("jogXplus"));
    ASSERT_NE(xPlus, nullptr);
    EXPECT_TRUE(xPlus->isEnabled());

    panel.answerNextProgramPrompt(true);
    ASSERT_TRUE(waitFor([&] { return completed; }));
    std::vector<std::string> both = texts(m::prepareProgram(first));
    const std::vector<std::string> b = texts(m::prepareProgram(second));
    both.insert(both.end(), b.begin(), b.end());
    EXPECT_EQ(jobLinesReceived(server), both);
    // One job log per program, next to it, naming the last acknowledged line.
    const m::JobLogSummary logA = m::readJobLog(dir.filePath(QStringLiteral("01-side-a.joblog")).toStdString());
    const m::JobLogSummary logB = m::readJobLog(dir.filePath(QStringLiteral("02-side-b.joblog")).toStdString());
    EXPECT_EQ(logA.lastAcknowledgedSourceLine, 6);
    EXPECT_EQ(logA.acknowledged, 4u);
    EXPECT_EQ(logB.lastAcknowledgedSourceLine, 7);
    EXPECT_EQ(logB.acknowledged, 5u);
    EXPECT_EQ(logA.endState.value_or(""), "Finished");
    EXPECT_EQ(logB.endState.value_or(""), "Finished");
}

TEST(MachinePanel, TheEtaComesFromTheTimeEstimateAndDecreasesToZero)
{
    test::qtTestApp();
    m::SimServer server(simOptions(20));
    MachinePanel panel(/*interactive=*/false);
    connectPanel(panel, server);
    // Six 100 mm moves at 3000 mm/min: 2 s each at the feed, about 12 s in all.
    ASSERT_TRUE(panel.setProgram(QStringLiteral("eta.nc"),
                                 QStringLiteral("G21 G90\nG0 X0 Y0 Z5\nG1 X100 F3000\nG1 Y100\nG1 X0\nG1 Y0\n"
                                                "G1 X100\nG1 Y100\nG0 Z5\n"))
                    .isEmpty());
    const double total = panel.estimatedSeconds();
    EXPECT_GT(total, 12.0);
    EXPECT_LT(total, 14.0);
    std::vector<double> etas;
    bool completed = false;
    QObject::connect(&panel.worker(), &MachineWorker::jobProgress, [&](const MachineJobProgress& p) {
        if (p.etaEstimated) etas.push_back(p.etaSeconds);
    });
    QObject::connect(&panel, &MachinePanel::jobCompleted, [&] { completed = true; });
    panel.startJob();
    ASSERT_TRUE(waitFor([&] { return completed; }));
    ASSERT_GE(etas.size(), 2u);
    EXPECT_LE(etas.front(), total + 1e-9);
    for (std::size_t i = 1; i < etas.size(); ++i) EXPECT_LE(etas[i], etas[i - 1] + 1e-9) << i;
    EXPECT_LT(etas.back(), etas.front());
    EXPECT_DOUBLE_EQ(etas.back(), 0.0);
    // It went down while the machine moved, not only at the end.
    EXPECT_TRUE(std::any_of(etas.begin(), etas.end(), [&](double e) { return e > 0.0 && e < etas.front() - 0.05; }));
    const QString shown = panel.findChild<QLabel*>(QStringLiteral("eta"))->text();
    EXPECT_TRUE(shown.startsWith(QStringLiteral("ETA 0 s"))) << shown.toStdString();
}

TEST(MachinePanel, TheDroShowsTheSimulatorsAPositionAfterAJogAndZeroMovesTheWorkOrigin)
{
    test::qtTestApp();
    m::SimServer server(simOptions(100));
    MachinePanel panel(/*interactive=*/false);
    panel.connectTo(tcpLink(server));
    ASSERT_TRUE(waitFor([&] { return panel.isConnected() && panel.snapshot().status.wpos.has_value(); }));
    EXPECT_EQ(panel.axisText(3, false), QStringLiteral("0.000°"));

    // Step 10, then A+ twice: A = 20 degrees.
    auto* step = panel.findChild<QComboBox*>(QStringLiteral("jogStep"));
    ASSERT_NE(step, nullptr);
    step->setCurrentIndex(step->findData(10.0));
    auto* aPlus = panel.findChild<QToolButton*>(QStringLiteral("jogAplus"));
    ASSERT_NE(aPlus, nullptr);
    aPlus->click();
    ASSERT_TRUE(waitFor([&] { return panel.axisText(3, false) == QStringLiteral("10.000°"); }))
        << panel.axisText(3, false).toStdString();
    aPlus->click();
    ASSERT_TRUE(waitFor([&] {
        return panel.axisText(3, false) == QStringLiteral("20.000°") && panel.snapshot().status.state == m::MachineState::Idle;
    })) << panel.axisText(3, false).toStdString();
    double simA = 0;
    server.inspect([&](const m::SimGrbl& sim) { simA = sim.position()[3]; });
    EXPECT_DOUBLE_EQ(simA, 20.0);
    EXPECT_EQ(panel.axisText(3, true), QStringLiteral("20.000°"));
    EXPECT_EQ(panel.axisText(0, false), QStringLiteral("0.000 mm"));

    // A=0: the work coordinate becomes 0, the machine coordinate stays.
    panel.worker().zeroAxis(3);
    ASSERT_TRUE(waitFor([&] { return panel.axisText(3, true) == QStringLiteral("0.000°"); }))
        << panel.axisText(3, true).toStdString();
    EXPECT_EQ(panel.axisText(3, false), QStringLiteral("20.000°"));
    server.inspect([](const m::SimGrbl& sim) { EXPECT_DOUBLE_EQ(sim.workOffset()[3], 20.0); });
}

TEST(MachinePanel, APulledCableShowsTheLastAcknowledgedLineAndOffersReconnect)
{
    test::qtTestApp();
    m::SimServer server(simOptions(1)); // real time: the job is still running when the cable goes
    MachinePanel panel(/*interactive=*/false);
    panel.connectTo(tcpLink(server));
    ASSERT_TRUE(waitFor([&] { return panel.isConnected(); }));
    ASSERT_TRUE(panel.setProgram(QStringLiteral("long.nc"), QStringLiteral("G21 G90\nG1 X100 F600\nG1 X0\n")).isEmpty());
    qint64 lastAck = -1;
    QObject::connect(&panel.worker(), &MachineWorker::disconnected,
                     [&](const QString&, qint64 ack, const QString&, bool byUser) {
                         if (!byUser) lastAck = ack;
                     });
    panel.startJob();
    ASSERT_TRUE(waitFor([&] { return panel.progress().acknowledged >= 2; }));
    server.unplug();
    ASSERT_TRUE(waitFor([&] { return !panel.isConnected() && lastAck >= 0; }));
    EXPECT_EQ(lastAck, panel.progress().lastAcknowledgedSourceLine);
    EXPECT_GE(lastAck, 2);
    EXPECT_EQ(panel.resumeLine(), lastAck + 1); // pre-filled for the resume
    EXPECT_TRUE(panel.reconnectOffered());
    EXPECT_FALSE(panel.jobActive());
    EXPECT_EQ(panel.stateText(), QStringLiteral("Not connected"));

    server.replug();
    auto* reconnect = panel.findChild<QPushButton*>(QStringLiteral("reconnect"));
    ASSERT_NE(reconnect, nullptr);
    reconnect->click();
    ASSERT_TRUE(waitFor([&] { return panel.isConnected(); }));
    EXPECT_FALSE(panel.reconnectOffered());
}

} // namespace
} // namespace fresa::app
