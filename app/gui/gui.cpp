// SPDX-License-Identifier: GPL-3.0-or-later
#include "gui/gui.hpp"

#include "gui/job_panel.hpp"
#include "gui/machine_panel.hpp"
#include "gui/compose_panel.hpp"
#include "gui/main_window.hpp"
#include "gui/model_view.hpp"
#include "gui/plan_panel.hpp"
#include "gui/simulate_panel.hpp"

#include "fresa/core/error.hpp"

#include <QApplication>
#include <QElapsedTimer>
#include <QFileInfo>
#include <QImage>
#include <QImageWriter>
#include <QSettings>
#include <QTimer>

#include <algorithm>
#include <clocale>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>
#include <system_error>
#include <unistd.h>

namespace fresa::app {
namespace {

/// Writes `image` as PNG to `path` atomically: a temporary file beside it, then rename,
/// so an interrupted run never leaves a half-written screenshot. Returns "" or an error.
std::string writePngAtomically(const QImage& image, const std::string& path)
{
    const std::filesystem::path target(path);
    std::filesystem::path temp = target;
    temp += ".tmp-" + std::to_string(::getpid());
    QImageWriter writer(QString::fromStdString(temp.string()), "png");
    if (!writer.write(image)) {
        std::error_code ignored;
        std::filesystem::remove(temp, ignored);
        return path + ": cannot write the screenshot: " + writer.errorString().toStdString();
    }
    std::error_code ec;
    std::filesystem::rename(temp, target, ec);
    if (ec) {
        std::error_code ignored;
        std::filesystem::remove(temp, ignored);
        return path + ": cannot write the screenshot: " + ec.message();
    }
    return {};
}

bool isProject(const GuiOptions& options);

/// Measures how late a 10 ms timer fires on the UI thread while background work runs: the
/// lateness is the time a user's click or repaint would wait. start() / stop() bracket
/// the work; report() prints the figures.
class LatencyProbe {
public:
    static constexpr int intervalMs = 10;
    explicit LatencyProbe(QObject* parent) : timer_(parent)
    {
        timer_.setTimerType(Qt::PreciseTimer);
        timer_.setInterval(intervalMs);
        QObject::connect(&timer_, &QTimer::timeout, parent, [this] {
            const qint64 now = clock_.nsecsElapsed();
            lateness_.push_back(std::max(0.0, static_cast<double>(now - last_) * 1e-6 - intervalMs));
            if (std::getenv("FRESA_LATENCY_TRACE") && lateness_.back() > 20)
                std::printf("late %.1f ms at %.2f s\n", lateness_.back(), static_cast<double>(now) * 1e-9);
            last_ = now;
        });
    }
    void start()
    {
        lateness_.clear();
        clock_.start();
        last_ = 0;
        timer_.start();
    }
    void stop()
    {
        if (!timer_.isActive()) return;
        timer_.stop();
        seconds_ = static_cast<double>(clock_.nsecsElapsed()) * 1e-9;
    }
    void report(const std::string& what) const
    {
        std::vector<double> sorted = lateness_;
        std::sort(sorted.begin(), sorted.end());
        const double worst = sorted.empty() ? 0.0 : sorted.back();
        const double p99 = sorted.empty() ? 0.0 : sorted[std::min(sorted.size() - 1, sorted.size() * 99 / 100)];
        std::printf("ui latency while %s: worst %.1f ms, 99th percentile %.1f ms, %zu ticks of %d ms over %.1f s "
                    "(target: worst < 50 ms)\n",
                    what.c_str(), worst, p99, sorted.size(), intervalMs, seconds_);
        std::fflush(stdout);
    }

private:
    QTimer timer_;
    QElapsedTimer clock_;
    qint64 last_ = 0;
    double seconds_ = 0;
    std::vector<double> lateness_;
};

/// Checks the scripted-mode options and applies them to the (shown) window: the plan
/// overrides to the Plan panel, then the workspace. Returns "" or the error to print.
std::string applyOptions(MainWindow& window, const GuiOptions& options)
{
    MainWindow::Workspace workspace = options.runPlan ? MainWindow::Workspace::Plan : MainWindow::Workspace::Model;
    if (const auto named = MainWindow::workspaceFromName(options.workspace)) workspace = *named;
    else if (!options.workspace.empty()) {
        std::string names;
        for (int i = 0; i < MainWindow::workspaceCount; ++i)
            names += std::string(i > 0 ? ", " : "") + MainWindow::workspaceName(static_cast<MainWindow::Workspace>(i));
        return "--workspace: '" + options.workspace + "' is not one of " + names;
    }
    if (isProject(options) && (options.runPlan || !options.planOverrides.empty() || !options.jobOverrides.empty()))
        return "--run, --plan-set and --job-set take a model; a project brings its own parameters and results";
    if (options.runPlan && options.openFile.empty()) return "--run needs a model to open (--open FILE)";
    if (MainWindow::isCharacterFile(QString::fromStdString(options.openFile)) &&
        (options.runPlan || !options.planOverrides.empty() || !options.jobOverrides.empty()))
        return "--run, --plan-set and --job-set take a model; a character opens in the Compose workspace";
    if (options.latencyReport && (!options.runPlan || options.screenshot.empty()))
        return "--latency-report needs --run and --screenshot";
    if (options.setup < 0) return "--setup: expected a setup number from 1";
    if (options.setup > 0 && !(options.runPlan && workspace == MainWindow::Workspace::Toolpaths))
        return "--setup needs --workspace toolpaths --run";
    for (const auto& [name, value] : options.jobOverrides) {
        try {
            if (!window.jobPanel()->setValue(name, value))
                return "--job-set: '" + name + "' is not a job parameter (see fresa job --help)";
        } catch (const core::Error& e) {
            return std::string("--job-set: ") + e.what();
        }
    }
    for (const auto& [name, value] : options.planOverrides) {
        try {
            if (!window.planPanel()->setValue(name, value))
                return "--plan-set: '" + name + "' is not a plan parameter (see fresa plan --help)";
        } catch (const core::Error& e) {
            return std::string("--plan-set: ") + e.what();
        }
    }
    window.setWorkspace(workspace);
    if (options.machineSim) window.machinePanel()->connectSimulator();
    return {};
}

bool isProject(const GuiOptions& options)
{
    return QFileInfo(QString::fromStdString(options.openFile)).suffix().toLower() == QLatin1String("fresa");
}

/// --run in the Simulate workspace: the plan, the toolpaths, then the verification.
bool runsSimulation(const GuiOptions& options)
{
    return options.runPlan && options.workspace == "simulate";
}

/// --run that needs toolpaths: the Toolpaths and Simulate workspaces.
bool runsToolpaths(const GuiOptions& options)
{
    return options.runPlan && (options.workspace == "toolpaths" || runsSimulation(options));
}

/// Screenshot mode: show the window at the requested size, load the model (and plan it
/// with --run), let the layout settle, grab the whole window (panel included) and quit.
int runScreenshot(QApplication& app, const GuiOptions& options)
{
    MainWindow window(/*interactive=*/false);
    window.resize(options.width, options.height);
    window.show();
    if (const std::string error = applyOptions(window, options); !error.empty()) {
        std::fprintf(stderr, "fresa: %s\n", error.c_str());
        return 2;
    }

    int exitCode = 0;
    // The screenshot waits for the workspace's content and, with --machine-sim, for the
    // simulator's first position report (work and machine coordinates in the DRO).
    bool contentReady = false;
    bool machineReady = !options.machineSim;
    bool captured = false;
    auto grabNow = [&] {
        if (!contentReady || !machineReady || captured) return;
        captured = true;
        // Two event-loop rounds after the model is on screen: the dock and the tree have
        // their final sizes and the GL view has been exposed once.
        QTimer::singleShot(300, &window, [&] {
            const QImage image = window.grabWindow();
            const std::string error = writePngAtomically(image, options.screenshot);
            if (!error.empty()) {
                std::fprintf(stderr, "fresa: %s\n", error.c_str());
                exitCode = 1;
            }
            app.exit(exitCode);
        });
    };
    auto capture = [&] {
        contentReady = true;
        grabNow();
    };
    if (options.machineSim) {
        MachinePanel* machine = window.machinePanel();
        QObject::connect(machine, &MachinePanel::statusShown, &window, [&, machine] {
            if (!machine->snapshot().status.wpos || !machine->snapshot().status.mpos) return;
            machineReady = true;
            grabNow();
        });
        QObject::connect(&machine->worker(), &MachineWorker::connectFailed, &window, [&](const QString& message) {
            std::fprintf(stderr, "fresa: --machine-sim: %s\n", message.toStdString().c_str());
            exitCode = 1;
            app.exit(1);
        });
    }
    // A project restores its own plan and toolpaths: the screenshot waits for that.
    QObject::connect(&window, &MainWindow::projectRestored, &window, [&](bool, const QString& notes) {
        if (!notes.isEmpty()) std::fprintf(stderr, "fresa: %s\n", notes.toStdString().c_str());
        capture();
    });
    LatencyProbe probe(&window);
    const auto workDone = [&] {
        if (!options.latencyReport) return;
        probe.stop();
        probe.report(std::string(runsToolpaths(options) ? "planning and making the toolpaths of " : "planning ") +
                     QFileInfo(QString::fromStdString(options.openFile)).fileName().toStdString());
    };
    QObject::connect(&window, &MainWindow::modelShown, &window, [&](const QString&) {
        if (isProject(options)) return;
        const auto run = [&] {
            if (options.latencyReport) probe.start();
            if (runsToolpaths(options)) window.startJob();
            else window.startPlan();
        };
        if (!options.runPlan) capture();
        // The latency figure is about the UI while the work runs: the model's first frames
        // (the view's first render of a large mesh, which a user waits for anyway) are drawn
        // before the work and the measurement start.
        else if (options.latencyReport) QTimer::singleShot(1000, &window, run);
        else run();
    });
    QObject::connect(&window, &MainWindow::planShown, &window, [&] {
        if (!runsToolpaths(options) && !isProject(options)) {
            workDone();
            capture();
        }
    });
    QObject::connect(window.simulatePanel(), &SimulatePanel::verified, &window, [&] {
        if (runsSimulation(options)) capture();
    });
    const auto simulationFailed = [&](const QString& message) {
        if (!runsSimulation(options)) return;
        std::fprintf(stderr, "fresa: %s: cannot verify the job: %s\n", options.openFile.c_str(),
                     message.toStdString().c_str());
        exitCode = 1;
        app.exit(1);
    };
    QObject::connect(window.simulatePanel(), &SimulatePanel::verifyFailed, &window, simulationFailed);
    QObject::connect(window.simulatePanel(), &SimulatePanel::prepareFailed, &window, simulationFailed);
    QObject::connect(window.simulatePanel(), &SimulatePanel::verifyCancelled, &window,
                     [simulationFailed] { simulationFailed(QStringLiteral("cancelled")); });
    QObject::connect(&window, &MainWindow::jobShown, &window, [&] {
        if (isProject(options)) return;
        workDone();
        if (runsSimulation(options)) {
            window.simulatePanel()->verify();  // starts once the job is prepared
            return;
        }
        if (options.setup > 0 && !window.jobPanel()->selectSetup(options.setup - 1)) {
            std::fprintf(stderr, "fresa: --setup %d: the job has %d setups\n", options.setup,
                         window.jobPanel()->setupCount());
            exitCode = 2;
            app.exit(2);
            return;
        }
        capture();
    });
    const auto jobFailed = [&](const QString& message) {
        std::fprintf(stderr, "fresa: %s: cannot make the toolpaths: %s\n", options.openFile.c_str(),
                     message.toStdString().c_str());
        exitCode = 1;
        app.exit(1);
    };
    QObject::connect(&window, &MainWindow::jobFailed, &window, jobFailed);
    QObject::connect(&window, &MainWindow::jobCancelled, &window, [jobFailed] { jobFailed(QStringLiteral("cancelled")); });
    const auto planFailed = [&](const QString& message) {
        std::fprintf(stderr, "fresa: %s: cannot plan: %s\n", options.openFile.c_str(), message.toStdString().c_str());
        exitCode = 1;
        app.exit(1);
    };
    QObject::connect(&window, &MainWindow::planFailed, &window, planFailed);
    QObject::connect(&window, &MainWindow::planCancelled, &window, [planFailed] { planFailed(QStringLiteral("cancelled")); });
    QObject::connect(&window, &MainWindow::openFailed, &window, [&](const QString&, const QString& message) {
        std::fprintf(stderr, "fresa: %s\n", message.toStdString().c_str());
        exitCode = 1;
        app.exit(1);
    });
    // A rigged character opens in the Compose workspace: the screenshot waits for it.
    QObject::connect(window.composePanel(), &ComposePanel::characterLoaded, &window, [&](int) { capture(); });
    QObject::connect(window.composePanel(), &ComposePanel::loadFailed, &window, [&](const QString& message) {
        std::fprintf(stderr, "fresa: %s\n", message.toStdString().c_str());
        exitCode = 1;
        app.exit(1);
    });
    if (options.openFile.empty()) capture();
    else window.openFile(QString::fromStdString(options.openFile));
    const int loopCode = app.exec();
    return exitCode != 0 ? exitCode : loopCode;
}

} // namespace

int runGui(int argc, char** argv, const GuiOptions& options)
{
    // Before QApplication: every GL context Qt creates takes this format (VTK needs 3.2 core).
    ModelView::installDefaultSurfaceFormat();
    QApplication::setOrganizationName(QStringLiteral("Fresa"));
    QApplication::setApplicationName(QStringLiteral("Fresa"));
    QApplication::setAttribute(Qt::AA_UseHighDpiPixmaps);
    QApplication app(argc, argv);
    // Qt sets the C locale's LC_NUMERIC from the environment; the core parses numbers
    // with from_chars, but keep printf-style code elsewhere on the C locale as well.
    std::setlocale(LC_NUMERIC, "C");

    if (!options.screenshot.empty()) return runScreenshot(app, options);

    MainWindow window;
    // A size the user left the window at last time wins over the default size.
    if (!QSettings().contains(QStringLiteral("mainWindow/geometry"))) window.resize(options.width, options.height);
    window.show();
    if (const std::string error = applyOptions(window, options); !error.empty()) {
        std::fprintf(stderr, "fresa: %s\n", error.c_str());
        return 2;
    }
    if (options.runPlan) {
        // Plan the model given at start once it is on screen (not the ones opened later);
        // in the toolpaths workspace, make its toolpaths too.
        auto pending = std::make_shared<bool>(true);
        const bool toolpaths = runsToolpaths(options);
        QObject::connect(&window, &MainWindow::modelShown, &window, [&window, pending, toolpaths](const QString&) {
            if (!*pending) return;
            *pending = false;
            if (toolpaths) window.startJob();
            else window.startPlan();
        });
    }
    if (!options.openFile.empty()) window.openFile(QString::fromStdString(options.openFile));
    return app.exec();
}

} // namespace fresa::app
