// SPDX-License-Identifier: GPL-3.0-or-later
// Issue 7's end-to-end test in the real window (needs a display: ctest runs it under
// xvfb-run): open -> plan -> toolpaths -> simulate -> export -> stream to the simulated
// grblHAL controller, every program answered at its prompts, and the controller received
// every line of every program, in order.
#include "gui/job_panel.hpp"
#include "gui/machine_panel.hpp"
#include "gui/machine_worker.hpp"
#include "gui/main_window.hpp"
#include "gui/model_view.hpp"
#include "gui/plan_panel.hpp"
#include "gui/simulate_panel.hpp"
#include "gui/simulate_worker.hpp"

#include "fresa/machine/grbl_streamer.hpp"
#include "fresa/machine/sim_server.hpp"

#include "test_support.hpp"
#include "window_test_app.hpp"

#include <QApplication>
#include <QDir>
#include <QElapsedTimer>
#include <QTemporaryDir>

#include <fstream>
#include <functional>

namespace fresa::app {
namespace {

namespace fs = std::filesystem;
namespace m = fresa::machine;

QApplication& app() { return test::windowTestApp(); }

using test::waitUntil;

std::string slurp(const fs::path& p)
{
    std::ifstream in(p, std::ios::binary);
    return {std::istreambuf_iterator<char>(in), {}};
}

TEST(Workflow, OpenPlanToolpathsSimulateAndStreamTheWholeJobToTheSimulatedController)
{
    app();
    MainWindow window(/*interactive=*/false);
    window.resize(1400, 900);
    window.show();
    bool shown = false, jobShown = false, verified = false;
    QString failure;
    QObject::connect(&window, &MainWindow::modelShown, [&](const QString&) { shown = true; });
    QObject::connect(&window, &MainWindow::jobShown, [&] { jobShown = true; });
    QObject::connect(&window, &MainWindow::planFailed, [&](const QString& m) { failure = m; });
    QObject::connect(&window, &MainWindow::jobFailed, [&](const QString& m) { failure = m; });
    SimulatePanel* sim = window.simulatePanel();
    QObject::connect(sim, &SimulatePanel::verified, [&] { verified = true; });
    QObject::connect(sim, &SimulatePanel::verifyFailed, [&](const QString& m) { failure = m; });
    QObject::connect(sim, &SimulatePanel::prepareFailed, [&](const QString& m) { failure = m; });

    // Model: a smaller figurine in a small stock, so that the whole flow takes seconds.
    window.openFile(QString::fromStdString((test::sourceDir() / "resources" / "demo" / "figurine.stl").string()));
    ASSERT_TRUE(waitUntil([&] { return shown; }));
    for (const auto& [name, value] : std::vector<std::pair<std::string, std::string>>{
             {"axis-candidates", "60"}, {"side-directions", "12"}, {"taubin-iterations", "0"},
             {"model-height", "20"}, {"stock-diameter", "24"}, {"stock-length", "34"}})
        ASSERT_TRUE(window.planPanel()->setValue(name, value)) << name;
    // Toolpaths for the grblHAL controller the simulator is.
    for (const auto& [name, value] : std::vector<std::pair<std::string, std::string>>{
             {"grid-cell", "0.75"}, {"rest-resolution", "1"}, {"scallop", "0.2"}, {"finish-sample-step", "0.5"}})
        ASSERT_TRUE(window.jobPanel()->setValue(name, value)) << name;
    window.jobPanel()->setPost("grblhal");
    window.setWorkspace(MainWindow::Workspace::Toolpaths);
    window.startJob();  // plans first
    ASSERT_TRUE(waitUntil([&] { return jobShown || !failure.isEmpty(); }));
    ASSERT_TRUE(failure.isEmpty()) << failure.toStdString();
    ASSERT_NE(window.job(), nullptr);
    const std::size_t setups = window.job()->job.setups.size();
    ASSERT_GE(setups, 3u);

    // Simulate: the verification of the job on screen.
    window.setWorkspace(MainWindow::Workspace::Simulate);
    ASSERT_TRUE(sim->setValue("resolution", "0.5"));
    sim->verify();
    ASSERT_TRUE(waitUntil([&] { return verified || !failure.isEmpty(); }));
    ASSERT_TRUE(failure.isEmpty()) << failure.toStdString();
    ASSERT_NE(sim->verification(), nullptr);
    EXPECT_GT(sim->verification()->result.moves, 1000u);
    EXPECT_LT(sim->verification()->result.finalVolume, sim->verification()->result.stockVolume);
    EXPECT_EQ(sim->verification()->result.findingCounts[0], 0u) << "a rapid through material";

    // Export, then the Machine workspace streams the exported programs.
    QTemporaryDir folder;
    ASSERT_TRUE(folder.isValid());
    const QString jobDir = folder.filePath(QStringLiteral("job"));
    ASSERT_EQ(window.exportJob(jobDir), QString());
    MachinePanel* machine = window.machinePanel();
    EXPECT_EQ(machine->jobFolder(), jobDir);
    ASSERT_EQ(machine->programCount(), static_cast<int>(setups));

    m::SimServerOptions options = builtInSimulator();
    options.controller.speedup = 1e5;
    m::SimServer server(options);
    machine->setProfilesDir(QString::fromStdString((test::sourceDir() / "resources" / "machines").string()));
    window.setWorkspace(MainWindow::Workspace::Machine);
    MachineLink link;
    link.kind = MachineLink::Kind::Tcp;
    link.host = "127.0.0.1";
    link.tcpPort = server.tcpPort();
    machine->connectTo(link);
    ASSERT_TRUE(waitUntil([&] { return machine->isConnected() && machine->snapshot().status.wpos.has_value(); }, 20000));

    bool completed = false;
    QString ended;
    int nextPrompts = 0, pausePrompts = 0;
    QObject::connect(machine, &MachinePanel::nextProgramPrompted, [&](const QString&) {
        ++nextPrompts;
        QMetaObject::invokeMethod(machine, [machine] { machine->answerNextProgramPrompt(true); }, Qt::QueuedConnection);
    });
    QObject::connect(machine, &MachinePanel::pausePrompted, [&](const QString&) {
        ++pausePrompts;  // the manual tool change (T<n> M0)
        QMetaObject::invokeMethod(machine, [machine] { machine->answerPausePrompt(true); }, Qt::QueuedConnection);
    });
    QObject::connect(machine, &MachinePanel::errorPrompted, [&](const QString& text) { ended = text; });
    QObject::connect(machine, &MachinePanel::jobCompleted, [&] { completed = true; });
    machine->startJob();
    ASSERT_TRUE(waitUntil([&] { return completed || !ended.isEmpty(); }));
    ASSERT_TRUE(completed) << ended.toStdString();
    EXPECT_EQ(nextPrompts, static_cast<int>(setups) - 1);
    EXPECT_GE(pausePrompts, 1);

    // Every line of every program, in order, and nothing else but the panel's own commands.
    std::vector<std::string> expected;
    const QStringList programs = QDir(jobDir).entryList({QStringLiteral("*.nc")}, QDir::Files, QDir::Name);
    ASSERT_EQ(programs.size(), static_cast<int>(setups));
    for (const QString& p : programs)
        for (const m::StreamLine& l : m::prepareProgram(slurp(QDir(jobDir).filePath(p).toStdString()), p.toStdString()))
            expected.push_back(l.text);
    std::vector<std::string> received;
    for (const std::string& l : server.receivedLines())
        if (!l.empty() && l.front() != '$') received.push_back(l);
    EXPECT_EQ(received.size(), expected.size());
    EXPECT_TRUE(received == expected) << "the controller did not receive the programs exactly";
}

} // namespace
} // namespace fresa::app
