// SPDX-License-Identifier: GPL-3.0-or-later
// The Simulate workspace: the SimulatePanel verifies the job on screen off the UI thread
// with the figures of cam::runVerify on the same input, cancels and stays usable, jumps to
// a finding's G-code line, and plays the job back on a coarse stock whose end volume is
// runVerify's and whose start comes back when seeking back. The screenshot test needs a
// display (run under xvfb-run -a) and writes /tmp/sim.png.
#include "gui/job_worker.hpp"
#include "gui/model_view.hpp"
#include "gui/simulate_panel.hpp"
#include "gui/text_format.hpp"

#include "fresa/cam/job.hpp"
#include "fresa/cam/plan.hpp"
#include "fresa/core/io.hpp"
#include "fresa/machine/profile.hpp"
#include "fresa/machine/tool_library.hpp"

#include "qt_test_app.hpp"
#include "test_support.hpp"

#include <QElapsedTimer>
#include <QEventLoop>
#include <QHBoxLayout>
#include <QImage>
#include <QLabel>
#include <QPainter>
#include <QPlainTextEdit>
#include <QMouseEvent>
#include <QPushButton>
#include <QRadioButton>
#include <QGuiApplication>
#include <QTextBlock>
#include <QTreeWidget>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <functional>
#include <set>

namespace fresa::app {
namespace {

namespace fs = std::filesystem;

fs::path resources() { return test::sourceDir() / "resources"; }
fs::path demoModel() { return resources() / "demo" / "figurine.stl"; }

QApplication& app()
{
    // The default GL format must be set before the QApplication exists (VTK's 3.2 core
    // profile); when another test file made it first, this is a no-op.
    static const bool once = [] {
        ModelView::installDefaultSurfaceFormat();
        return true;
    }();
    (void)once;
    return test::qtTestApp();
}

bool waitUntil(const std::function<bool()>& done, int timeoutMs = 60000)
{
    app();
    QElapsedTimer timer;
    timer.start();
    while (!done() && timer.elapsed() < timeoutMs) QCoreApplication::processEvents(QEventLoop::WaitForMoreEvents, 20);
    return done();
}

void settle(int ms)
{
    QElapsedTimer timer;
    timer.start();
    while (timer.elapsed() < ms) QCoreApplication::processEvents(QEventLoop::AllEvents, 20);
}

/// A left click at `at` (widget coordinates): press and release, as the mouse sends them.
void click(QWidget* widget, const QPoint& at)
{
    const QPointF local(at), global(widget->mapToGlobal(at));
    QMouseEvent press(QEvent::MouseButtonPress, local, global, Qt::LeftButton, Qt::LeftButton, Qt::NoModifier);
    QCoreApplication::sendEvent(widget, &press);
    QMouseEvent release(QEvent::MouseButtonRelease, local, global, Qt::LeftButton, Qt::NoButton, Qt::NoModifier);
    QCoreApplication::sendEvent(widget, &release);
}

/// The demo figurine as a small job: 20 mm tall in a 24 x 34 mm stock, coarse parameters
/// (those of job_panel_test.cpp), so that a whole verification takes well under a second.
std::shared_ptr<const JobOutcome> smallJob()
{
    static const std::shared_ptr<const JobOutcome> job = []() -> std::shared_ptr<const JobOutcome> {
        auto plan = std::make_shared<PlanOutcome>();
        for (const auto& [name, value] : std::vector<std::pair<std::string, std::string>>{
                 {"axis-candidates", "60"}, {"side-directions", "12"}, {"taubin-iterations", "0"},
                 {"model-height", "20"}, {"stock-diameter", "24"}, {"stock-length", "34"}})
            cam::setPlanParameter(plan->params, name, value);
        core::NullProgress quiet;
        plan->plan = cam::runPlan(core::readMesh(demoModel()), plan->params, quiet);
        plan->segmentation = cam::segmentationMesh(plan->plan);
        JobRequest r;
        for (const auto& [name, value] : std::vector<std::pair<std::string, std::string>>{
                 {"grid-cell", "0.75"}, {"rest-resolution", "1"}, {"scallop", "0.1"}, {"finish-sample-step", "0.4"}})
            EXPECT_TRUE(cam::setJobParameter(r.params, name, value)) << name;
        r.machine = machine::loadProfileByName("stepcraft-2840-4th-axis", resources());
        r.tools = machine::loadToolLibrary(resources() / "tools" / "tools.json");
        r.dialect = gcode::parseDialect(r.machine.post);
        JobWorker worker;
        std::shared_ptr<JobOutcome> made;
        QString failure;
        QObject::connect(&worker, &JobWorker::finished, [&](std::shared_ptr<JobOutcome> o) { made = o; });
        QObject::connect(&worker, &JobWorker::failed, [&](const QString& m) { failure = m; });
        worker.run(plan, demoModel().string(), 7, r);
        waitUntil([&] { return !worker.busy(); });
        if (!made) ADD_FAILURE() << "job: " << failure.toStdString();
        return made;
    }();
    return job;
}

/// The small job with the flutes of its roughing tool cut from 12 to 5 mm in the job's own
/// tool copies (job.json): next to the walls its levels leave taller than that, the shank
/// meets material, which the verification must list (48 findings at 0.5 mm). The job
/// itself keeps every shank and holder clear, so it has no finding of its own to click.
std::shared_ptr<const JobOutcome> smallJobWithFindings()
{
    static const std::shared_ptr<const JobOutcome> job = []() -> std::shared_ptr<const JobOutcome> {
        if (!smallJob()) return nullptr;
        auto copy = std::make_shared<JobOutcome>(*smallJob());
        for (auto& s : copy->job.setups)
            for (auto& op : s.operations)
                if (op.name.rfind("roughing", 0) == 0) op.tool.fluteLength = 5.0;
        return copy;
    }();
    return job;
}

struct PanelEvents {
    int prepared = 0, verified = 0, failed = 0, cancelled = 0;
    QString lastFailure;
    explicit PanelEvents(SimulatePanel& p)
    {
        QObject::connect(&p, &SimulatePanel::prepared, [this] { ++prepared; });
        QObject::connect(&p, &SimulatePanel::verified, [this] { ++verified; });
        QObject::connect(&p, &SimulatePanel::verifyFailed, [this](const QString& m) {
            ++failed;
            lastFailure = m;
        });
        QObject::connect(&p, &SimulatePanel::prepareFailed, [this](const QString& m) {
            ++failed;
            lastFailure = m;
        });
        QObject::connect(&p, &SimulatePanel::verifyCancelled, [this] { ++cancelled; });
    }
};

/// A panel with the small job prepared and verified at 0.5 mm (fast), shared by the tests
/// that only read it.
struct Verified {
    QWidget* window = new QWidget;  ///< the view and the panel side by side (leaked with the process)
    ModelView& view = *new ModelView(window);
    SimulatePanel& panel = *new SimulatePanel(&view, window);
    PanelEvents events{panel};
    Verified()
    {
        auto* layout = new QHBoxLayout(window);
        layout->addWidget(&view, 3);
        layout->addWidget(&panel, 2);
        window->resize(1400, 850);
        view.setScene(ModelView::Scene::Simulate);
        panel.setJob(smallJobWithFindings());
        EXPECT_TRUE(panel.setValue("resolution", "0.5"));
        EXPECT_TRUE(panel.setValue("mesh-cell", "0.5"));
        EXPECT_EQ(panel.verify(), nullptr);  // still preparing: it starts when the job is read
        EXPECT_TRUE(panel.verifying());
        EXPECT_TRUE(waitUntil([&] { return events.verified + events.failed + events.cancelled > 0; }));
        EXPECT_EQ(events.failed, 0) << events.lastFailure.toStdString();
    }
};

Verified& verified()
{
    static Verified* v = [] {
        app();
        return new Verified;  // lives to the end of the process, as the QApplication does
    }();
    return *v;
}

TEST(SimulatePanel, VerifiesOffTheUiThreadWithTheFiguresOfRunVerify)
{
    app();
    ASSERT_NE(smallJob(), nullptr);
    Verified& v = verified();
    ASSERT_EQ(v.events.verified, 1);
    EXPECT_EQ(v.events.prepared, 1);
    const auto outcome = v.panel.verification();
    ASSERT_NE(outcome, nullptr);
    const auto input = v.panel.input();
    ASSERT_NE(input, nullptr);
    // The job folder as the panel staged it: every setup but the mold, with its program.
    std::size_t nonMold = 0;
    for (const auto& s : smallJob()->job.setups) nonMold += s.kind != cam::Setup::Kind::Mold;
    EXPECT_EQ(input->input.setups.size(), nonMold);
    ASSERT_EQ(input->programText.size(), input->input.setups.size());
    EXPECT_FALSE(input->steps.empty());
    EXPECT_EQ(input->setupFirstStep.size(), input->input.setups.size() + 1);

    // The same verification on the same input, here on the test thread.
    const cam::VerifyParams params = v.panel.verifyParams();
    EXPECT_EQ(params.resolution, 0.5);
    EXPECT_EQ(params.tolerance, cam::VerifyParams{}.tolerance);
    core::NullProgress quiet;
    const cam::VerifyResult direct = cam::runVerify(input->input, params, quiet);
    const cam::VerifyResult& shown = outcome->result;
    EXPECT_EQ(shown.passed, direct.passed);
    EXPECT_EQ(shown.reachableWithinShare, direct.reachableWithinShare);
    EXPECT_EQ(shown.maxGouge, direct.maxGouge);
    EXPECT_EQ(shown.leftoverArea, direct.leftoverArea);
    EXPECT_EQ(shown.findingCounts, direct.findingCounts);
    EXPECT_EQ(shown.finalVolume, direct.finalVolume);
    std::size_t findings = 0;
    for (auto c : direct.findingCounts) findings += c;

    // The summary says those figures.
    auto* summary = v.panel.findChild<QLabel*>(QStringLiteral("verifySummary"));
    ASSERT_NE(summary, nullptr);
    const std::string text = summary->text().toStdString();
    EXPECT_NE(text.find(direct.passed ? "PASSED" : "FAILED"), std::string::npos) << text;
    EXPECT_NE(text.find(fixed(direct.reachableWithinShare, 2) + " %"), std::string::npos) << text;
    EXPECT_NE(text.find(fixed(direct.maxGouge, 3) + " mm"), std::string::npos) << text;
    EXPECT_NE(text.find(fixed(direct.realLeftoverArea, 1) + " mm²</b> missed"), std::string::npos) << text;
    EXPECT_NE(text.find(fixed(direct.declaredLeftoverArea, 1) + " mm² on faces declared"), std::string::npos) << text;
    EXPECT_NE(text.find("Findings: <b>" + std::to_string(findings) + "</b>"), std::string::npos) << text;
    // The findings list and the deviation part in the view, one value per part vertex.
    auto* list = v.panel.findChild<QTreeWidget*>(QStringLiteral("findingList"));
    ASSERT_NE(list, nullptr);
    EXPECT_EQ(list->topLevelItemCount(), static_cast<int>(direct.findings.size()));
    EXPECT_TRUE(v.view.hasSimulatedPart());
    EXPECT_EQ(outcome->partDeviation.size(), shown.simulated.vertexCount());
    EXPECT_GT(shown.simulated.faceCount(), 100u);
}

TEST(SimulatePanel, TransfersEachPartVertexTheDeviationOfTheNearestModelVertex)
{
    core::Mesh model;
    model.vertices = {{0, 0, 0}, {10, 0, 0}, {0, 10, 0}, {10, 10, 5}};
    const std::vector<double> deviation{-0.1, 0.2, 0.3, 0.4};
    core::Mesh part;
    part.vertices = {{0.4, 0.1, 0}, {9, 1, 0}, {1, 9, 0.5}, {9.6, 9.9, 4}, {30, 30, 30}, {-20, 0, 0}};
    const std::vector<double> got = transferDeviation(model, deviation, part);
    EXPECT_EQ(got, (std::vector<double>{-0.1, 0.2, 0.3, 0.4, 0.4, -0.1}));
    EXPECT_EQ(transferDeviation(core::Mesh{}, {}, part), std::vector<double>(part.vertexCount(), 0.0));
}

TEST(SimulatePanel, CancelStopsTheVerificationAndThePanelStaysUsable)
{
    app();
    ASSERT_NE(smallJob(), nullptr);
    ModelView view;
    SimulatePanel panel(&view);
    PanelEvents events(panel);
    panel.setJob(smallJob());
    ASSERT_TRUE(waitUntil([&] { return events.prepared > 0 || events.failed > 0; }));
    ASSERT_EQ(events.prepared, 1) << events.lastFailure.toStdString();
    // The slow default resolution of the CLI: still running when the cancel comes.
    ASSERT_TRUE(panel.setValue("resolution", "0.05"));
    const auto progress = panel.verify();
    ASSERT_NE(progress, nullptr);
    EXPECT_TRUE(panel.verifying());
    panel.cancel();
    ASSERT_TRUE(waitUntil([&] { return !panel.verifying(); }));
    EXPECT_EQ(events.cancelled, 1);
    EXPECT_EQ(events.verified, 0);
    EXPECT_EQ(panel.verification(), nullptr);
    auto* button = panel.findChild<QPushButton*>(QStringLiteral("verifyButton"));
    ASSERT_NE(button, nullptr);
    EXPECT_TRUE(button->isEnabled());

    // Usable: a verification at a coarse resolution now finishes, clicked from the button.
    ASSERT_TRUE(panel.setValue("resolution", "1"));
    ASSERT_TRUE(panel.setValue("mesh-cell", "1"));
    button->click();
    ASSERT_TRUE(waitUntil([&] { return events.verified > 0 || events.failed > 0; }));
    EXPECT_EQ(events.verified, 1) << events.lastFailure.toStdString();
    ASSERT_NE(panel.verification(), nullptr);
    EXPECT_EQ(panel.verification()->params.resolution, 1.0);

    // A bad parameter is refused by the editor, nothing starts.
    EXPECT_THROW(panel.setValue("resolution", "-1"), core::UsageError);
    // A new job drops the result (stale) at once.
    panel.clearJob();
    EXPECT_EQ(panel.verification(), nullptr);
    EXPECT_FALSE(panel.hasJob());
    EXPECT_FALSE(view.hasSimulation());
}

TEST(SimulatePanel, ClickingAFindingShowsItsProgramLineAndMarksItsPlace)
{
    Verified& v = verified();
    ASSERT_NE(v.panel.verification(), nullptr);
    const auto& findings = v.panel.verification()->result.findings;
    ASSERT_GT(findings.size(), 0u) << "the small job has no finding to click";
    const auto input = v.panel.input();
    auto* list = v.panel.findChild<QTreeWidget*>(QStringLiteral("findingList"));
    auto* gcode = v.panel.findChild<QPlainTextEdit*>(QStringLiteral("gcodeView"));
    ASSERT_NE(list, nullptr);
    ASSERT_NE(gcode, nullptr);
    std::set<int> rows{0, static_cast<int>(findings.size()) - 1, static_cast<int>(findings.size()) / 2};
    for (int row : rows) {
        SCOPED_TRACE(row);
        const cam::VerifyFinding& f = findings[static_cast<std::size_t>(row)];
        ASSERT_GT(f.line, 0);
        // A real click on the row.
        v.window->show();
        list->scrollToItem(list->topLevelItem(row));
        const QRect rect = list->visualItemRect(list->topLevelItem(row));
        click(list->viewport(), rect.center());
        EXPECT_EQ(v.panel.selectedFinding(), row);
        // Its program, the line highlighted and the cursor on it.
        int k = -1;
        for (std::size_t s = 0; s < input->input.setups.size(); ++s)
            if (input->input.setups[s].index == f.setup) k = static_cast<int>(s);
        ASSERT_GE(k, 0);
        EXPECT_EQ(input->input.setups[static_cast<std::size_t>(k)].file, f.program);
        EXPECT_EQ(v.panel.shownProgram(), k);
        EXPECT_EQ(v.panel.highlightedLine(), f.line);
        EXPECT_EQ(gcode->textCursor().blockNumber(), f.line - 1);
        // That block is the program file's own line f.line.
        const std::string& program = input->programText[static_cast<std::size_t>(k)];
        std::size_t at = 0;
        for (int l = 1; l < f.line; ++l) at = program.find('\n', at) + 1;
        const std::string line = program.substr(at, program.find('\n', at) - at);
        EXPECT_EQ(gcode->textCursor().block().text().toStdString(), line);
        EXPECT_EQ(gcode->extraSelections().size(), 1);
        EXPECT_EQ(v.view.findingMarkerVisible(), f.hasWhere);
        // The playback slider went to that block: the pose's line is the finding's.
        EXPECT_EQ(input->poseAt(v.panel.position()).line, f.line);
        EXPECT_EQ(input->poseAt(v.panel.position()).setup, k);
    }
    EXPECT_FALSE(v.panel.selectFinding(static_cast<int>(findings.size())));
}

TEST(SimulatePanel, PlaybackToTheEndCutsRunVerifysVolumeAndSeekingBackRestoresTheStart)
{
    Verified& v = verified();
    ASSERT_NE(v.panel.verification(), nullptr);
    SimulatePanel& panel = v.panel;
    const auto input = panel.input();
    const std::size_t end = panel.positionCount();
    ASSERT_GT(end, 10u);
    const auto frameAt = [&](std::size_t position) {
        const bool ok = waitUntil([&] {
            return panel.lastFrame() && panel.lastFrame()->position == position && panel.position() == position;
        });
        return ok ? panel.lastFrame() : nullptr;
    };
    const double cell = 0.5;  // the playback stock's default cell
    const double start = cam::DexelStock::cylinder(input->input.stockDiameter, input->input.stockLength, cell).volume();

    // The start of setup 2, reached forwards.
    const std::size_t setup2 = input->setupFirstStep[1];
    ASSERT_GT(setup2, 0u);
    panel.seek(setup2);
    const auto atSetup2 = frameAt(setup2);
    ASSERT_NE(atSetup2, nullptr);
    EXPECT_LT(atSetup2->volume, start);
    EXPECT_GT(atSetup2->stock.faceCount(), 100u);

    // The end: close to the verification's final volume (its own stock is finer).
    panel.seek(end);
    const auto last = frameAt(end);
    ASSERT_NE(last, nullptr);
    const cam::VerifyResult& r = panel.verification()->result;
    const double removed = r.stockVolume - r.finalVolume;
    ASSERT_GT(removed, 0.3 * r.stockVolume);
    EXPECT_NEAR(last->volume, r.finalVolume, 0.03 * r.stockVolume)
        << "playback " << last->volume << " mm^3, verify " << r.finalVolume << " of " << r.stockVolume;
    // Here the verification ran at the playback's own 0.5 mm: the same cuts of the same
    // moves in the same order, so the same stock.
    if (panel.verification()->params.resolution == cell) {
        EXPECT_NEAR(last->volume, r.finalVolume, 1e-9 * r.stockVolume);
    }
    // The tool is drawn in the last setup, the playback layer shown.
    EXPECT_TRUE(v.view.simulationToolVisible());
    EXPECT_EQ(v.view.simulationLayer(), ModelView::SimulationLayer::Playback);

    // Back to setup 2's start: the snapshot, the same stock as on the way there.
    panel.seek(setup2);
    const auto again = frameAt(setup2);
    ASSERT_NE(again, nullptr);
    EXPECT_EQ(again->volume, atSetup2->volume);
    // Back to setup 1's start: the uncut stock.
    panel.seek(0);
    const auto first = frameAt(0);
    ASSERT_NE(first, nullptr);
    EXPECT_EQ(first->volume, start);
    EXPECT_EQ(input->poseAt(0).line, 0);
}

/// The window's pixels with the 3D view's own rendering painted in (QWidget::grab does not
/// read a GL widget back).
QImage grabWindow(QWidget& window, ModelView& view)
{
    QImage image = window.grab().toImage().convertToFormat(QImage::Format_RGB32);
    const QImage scene = view.grabView().convertToFormat(QImage::Format_RGB32);
    QPainter painter(&image);
    painter.drawImage(view.mapTo(&window, QPoint(0, 0)), scene.scaled(view.size()));
    return image;
}

TEST(SimulatePanel, ScreenshotOfThePanelAndTheDeviationViewIsNotBlank)
{
    app();
    // VTK needs a real GL context: the xcb platform under xvfb-run (QT_QPA_PLATFORM=xcb
    // LIBGL_ALWAYS_SOFTWARE=1), not the offscreen one the other tests use.
    if (std::getenv("DISPLAY") == nullptr || QGuiApplication::platformName() != QStringLiteral("xcb"))
        GTEST_SKIP() << "needs QT_QPA_PLATFORM=xcb under xvfb-run -a";
    Verified& v = verified();
    ASSERT_EQ(v.events.verified, 1);
    v.window->show();
    if (v.panel.findingCount() > 0) v.panel.selectFinding(0);
    auto* deviation = v.panel.findChild<QRadioButton*>(QStringLiteral("showDeviation"));
    ASSERT_NE(deviation, nullptr);
    deviation->setChecked(true);
    settle(300);
    const QImage image = grabWindow(*v.window, v.view);
    ASSERT_TRUE(image.save(QStringLiteral("/tmp/sim.png")));
    // Not blank: the deviation colours (red gouge, blue leftover, green within) and many
    // distinct colours in the view.
    const QImage scene = v.view.grabView().convertToFormat(QImage::Format_RGB32);
    int red = 0, blue = 0, green = 0;
    std::set<QRgb> colours;
    for (int y = 0; y < scene.height(); y += 2)
        for (int x = 0; x < scene.width(); x += 2) {
            const QRgb p = scene.pixel(x, y);
            colours.insert(p);
            if (qRed(p) > qGreen(p) + 60 && qRed(p) > qBlue(p) + 60) ++red;
            if (qBlue(p) > qRed(p) + 60 && qBlue(p) > qGreen(p) + 20) ++blue;
            if (qGreen(p) > qRed(p) + 25 && qGreen(p) > qBlue(p) + 25) ++green;
        }
    EXPECT_GT(colours.size(), 200u);
    EXPECT_GT(blue, 500);   // leftover: the small job's 3 mm cutter leaves plenty
    EXPECT_GT(green, 50);   // within tolerance

    // The playback layer: the stock and the tool at the start of setup 2.
    v.panel.seek(v.panel.input()->setupFirstStep[1] + 200);
    ASSERT_TRUE(waitUntil([&] { return v.panel.lastFrame() && v.panel.lastFrame()->position == v.panel.position(); }));
    settle(300);
    ASSERT_TRUE(grabWindow(*v.window, v.view).save(QStringLiteral("/tmp/sim-playback.png")));
    v.window->hide();
}

} // namespace
} // namespace fresa::app
