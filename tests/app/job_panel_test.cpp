// SPDX-License-Identifier: GPL-3.0-or-later
// The Toolpaths workspace: the Job panel generated from cam::jobParameterInfos(), the
// JobWorker that runs cam::runJob off the UI thread (finish, cancel), the setup stepper,
// the all-or-nothing job folder export, and a scripted `fresa gui --workspace toolpaths
// --run --screenshot` (needs a display: run the tests under xvfb-run; skipped without).
#include "gui/job_panel.hpp"
#include "gui/job_worker.hpp"

#include "fresa/cam/job.hpp"
#include "fresa/cam/plan.hpp"
#include "fresa/core/error.hpp"
#include "fresa/core/io.hpp"
#include "fresa/machine/profile.hpp"
#include "fresa/machine/tool_library.hpp"

#include "qt_test_app.hpp"
#include "test_support.hpp"

#include <QCheckBox>
#include <QComboBox>
#include <QDoubleSpinBox>
#include <QElapsedTimer>
#include <QEventLoop>
#include <QImage>
#include <QLabel>
#include <QLineEdit>
#include <QListWidget>
#include <QSpinBox>
#include <QTreeWidget>

#include <cmath>
#include <cstdlib>
#include <set>

namespace fresa::app {
namespace {

namespace fs = std::filesystem;
using Type = core::ParamInfo::Type;

fs::path resources() { return test::sourceDir() / "resources"; }
fs::path demoModel() { return resources() / "demo" / "figurine.stl"; }

TEST(JobPanel, OneEditorPerJobParameterWithTheDeclaredTypeRangeUnitAndHelp)
{
    test::qtTestApp();
    JobPanel panel(resources());
    const auto infos = cam::jobParameterInfos();
    ASSERT_FALSE(infos.empty());
    EXPECT_EQ(panel.editorCount(), infos.size());
    std::set<QString> names;
    for (const core::ParamInfo& info : infos) {
        SCOPED_TRACE(info.name);
        QWidget* w = panel.editor(info.name);
        ASSERT_NE(w, nullptr);
        EXPECT_EQ(w->objectName().toStdString(), info.name);
        EXPECT_TRUE(w->toolTip().contains(QString::fromStdString(info.help).toHtmlEscaped())) << w->toolTip().toStdString();
        names.insert(w->objectName());
        switch (info.type) {
        case Type::Real: {
            auto* spin = qobject_cast<QDoubleSpinBox*>(w);
            ASSERT_NE(spin, nullptr);
            if (std::isfinite(info.min)) {
                EXPECT_DOUBLE_EQ(spin->minimum(), info.min);
            }
            if (std::isfinite(info.max)) {
                EXPECT_DOUBLE_EQ(spin->maximum(), info.max);
            }
            if (info.unit == "mm") {
                EXPECT_EQ(spin->suffix(), QStringLiteral(" mm"));
            }
            if (info.unit.empty()) {
                EXPECT_TRUE(spin->suffix().isEmpty());
            }
            EXPECT_EQ(spin->value(), core::parseNumber(info.defaultText, info.name));
            break;
        }
        case Type::Integer: {
            auto* spin = qobject_cast<QSpinBox*>(w);
            ASSERT_NE(spin, nullptr);
            EXPECT_EQ(spin->minimum(), static_cast<int>(info.min));
            EXPECT_EQ(spin->maximum(), static_cast<int>(info.max));
            EXPECT_EQ(std::to_string(spin->value()), info.defaultText);
            break;
        }
        case Type::Boolean:
            ASSERT_NE(qobject_cast<QCheckBox*>(w), nullptr);
            EXPECT_EQ(qobject_cast<QCheckBox*>(w)->isChecked(), info.defaultText == "true");
            break;
        case Type::Text: ASSERT_NE(qobject_cast<QLineEdit*>(w), nullptr); break;
        case Type::Choice: {
            auto* combo = qobject_cast<QComboBox*>(w);
            ASSERT_NE(combo, nullptr);
            EXPECT_EQ(combo->count(), static_cast<int>(info.choices.size()));
            EXPECT_EQ(combo->currentText().toStdString(), info.defaultText);
            break;
        }
        }
    }
    EXPECT_EQ(names.size(), infos.size());
    EXPECT_EQ(panel.editor("no-such-parameter"), nullptr);
    // The roughing and finishing tables are in the panel too, not only the job's own.
    EXPECT_NE(panel.editor("scallop"), nullptr);
    EXPECT_NE(panel.editor("grid-cell"), nullptr);
}

TEST(JobPanel, ShowsTheDefaultsGivesBackWhatWasSetAndOffersTheMachinesAndPosts)
{
    test::qtTestApp();
    JobPanel panel(resources());
    EXPECT_EQ(panel.values(), cam::jobParameterValues(cam::JobParams{}));
    EXPECT_TRUE(panel.setValue("grid-cell", "0.5"));
    EXPECT_TRUE(panel.setValue("end-setups", "false"));
    EXPECT_TRUE(panel.setValue("scallop", "0.05"));
    const cam::JobParams p = panel.params();
    EXPECT_EQ(p.gridCell, 0.5);
    EXPECT_FALSE(p.endSetups);
    EXPECT_EQ(panel.values().at("scallop"), "0.05");
    EXPECT_FALSE(panel.setValue("no-such-parameter", "1"));
    EXPECT_THROW(panel.setValue("grid-cell", "7"), core::UsageError);  // beyond 2 mm
    EXPECT_EQ(panel.params().gridCell, 0.5);
    panel.resetToDefaults();
    EXPECT_EQ(panel.values(), cam::jobParameterValues(cam::JobParams{}));

    // The machine chooser lists resources/machines, `fresa job`'s default first chosen.
    const auto profiles = machine::listProfiles(resources() / "machines");
    auto* machines = panel.findChild<QComboBox*>(QStringLiteral("machine"));
    ASSERT_NE(machines, nullptr);
    EXPECT_EQ(machines->count(), static_cast<int>(profiles.size()));
    EXPECT_EQ(panel.machineName(), "stepcraft-2840-4th-axis");
    ASSERT_FALSE(profiles.empty());
    EXPECT_TRUE(panel.setMachine(profiles.front()));
    EXPECT_EQ(panel.machineName(), profiles.front());
    EXPECT_FALSE(panel.setMachine("no-such-machine"));
    EXPECT_FALSE(panel.post().has_value());  // the machine's own post
    panel.setPost("linuxcnc");
    ASSERT_TRUE(panel.post().has_value());
    EXPECT_EQ(*panel.post(), gcode::Dialect::LinuxCnc);
    EXPECT_THROW(panel.setPost("fanuc"), core::UsageError);
    panel.setPost("");
    EXPECT_FALSE(panel.post().has_value());

    // No resources: an empty chooser, not a crash.
    JobPanel bare(fs::path{});
    EXPECT_EQ(bare.machineName(), "");
}

template <class Done>
void waitFor(Done done, int timeoutMs = 120000)
{
    test::qtTestApp();
    QElapsedTimer timer;
    timer.start();
    while (!done() && timer.elapsed() < timeoutMs) QCoreApplication::processEvents(QEventLoop::WaitForMoreEvents, 50);
    const qint64 settle = timer.elapsed() + 200;
    while (timer.elapsed() < settle) QCoreApplication::processEvents(QEventLoop::AllEvents, 20);
}

struct JobRecorder {
    std::vector<std::shared_ptr<JobOutcome>> finished;
    std::vector<QString> failed;
    int cancelled = 0;
    std::size_t total() const { return finished.size() + failed.size() + static_cast<std::size_t>(cancelled); }
    explicit JobRecorder(JobWorker& worker)
    {
        QObject::connect(&worker, &JobWorker::finished, [this](std::shared_ptr<JobOutcome> o) { finished.push_back(o); });
        QObject::connect(&worker, &JobWorker::failed, [this](const QString& m) { failed.push_back(m); });
        QObject::connect(&worker, &JobWorker::cancelled, [this] { ++cancelled; });
    }
};

/// The demo model planned once for the file, with small parameters (those of
/// plan_panel_test.cpp; the job's below are coarser than tests/cli/test_job_cli.cpp's) to
/// keep the file's run time down.
std::shared_ptr<const PlanOutcome> demoPlan()
{
    static const std::shared_ptr<const PlanOutcome> plan = [] {
        auto o = std::make_shared<PlanOutcome>();
        cam::setPlanParameter(o->params, "axis-candidates", "60");
        cam::setPlanParameter(o->params, "side-directions", "12");
        cam::setPlanParameter(o->params, "taubin-iterations", "0");
        core::NullProgress quiet;
        o->plan = cam::runPlan(core::readMesh(demoModel()), o->params, quiet);
        o->segmentation = cam::segmentationMesh(o->plan);
        return o;
    }();
    return plan;
}

JobRequest fastRequest()
{
    JobRequest r;
    for (const auto& [name, value] : std::vector<std::pair<std::string, std::string>>{
             {"grid-cell", "0.75"}, {"rest-resolution", "1"}, {"scallop", "0.1"}, {"finish-sample-step", "0.4"}})
        EXPECT_TRUE(cam::setJobParameter(r.params, name, value)) << name;
    r.machine = machine::loadProfileByName("stepcraft-2840-4th-axis", resources());
    r.tools = machine::loadToolLibrary(resources() / "tools" / "tools.json");
    r.dialect = gcode::parseDialect(r.machine.post);
    return r;
}

/// One finished job of the demo model for the file (made by the worker).
std::shared_ptr<const JobOutcome> demoJob()
{
    static const std::shared_ptr<const JobOutcome> job = []() -> std::shared_ptr<const JobOutcome> {
        JobWorker worker;
        JobRecorder record(worker);
        worker.run(demoPlan(), demoModel().string(), 42, fastRequest());
        waitFor([&] { return !worker.busy(); });
        if (record.finished.size() != 1) {
            ADD_FAILURE() << "job: " << (record.failed.empty() ? "no result" : record.failed.front().toStdString());
            return nullptr;
        }
        return record.finished.front();
    }();
    return job;
}

TEST(JobWorker, MakesTheDemoJobOffTheUiThreadAndThePanelStepsThroughItsSetups)
{
    test::qtTestApp();
    const auto outcome = demoJob();
    ASSERT_NE(outcome, nullptr);
    const cam::Job& job = outcome->job;
    EXPECT_EQ(outcome->planId, 42u);
    EXPECT_EQ(outcome->request.params.gridCell, 0.75);
    EXPECT_EQ(outcome->source.file, demoModel().string());
    EXPECT_EQ(outcome->source.sha256.size(), 64u);
    ASSERT_GE(job.setups.size(), 3u);  // sides and the two ends
    // The JobPlan it ran on is the plan's: same faces, same charts.
    EXPECT_EQ(outcome->plan.model.faceCount(), demoPlan()->plan.prepared.model.faceCount());
    EXPECT_EQ(outcome->plan.charts.size(), demoPlan()->plan.segmentation.charts.size());
    double total = 0;
    for (const cam::Setup& s : job.setups) {
        SCOPED_TRACE(s.name);
        ASSERT_FALSE(s.operations.empty());
        EXPECT_FALSE(s.operations.front().path.empty());
        total += s.estimatedSeconds;
    }
    EXPECT_NEAR(total, job.estimatedSeconds, 1e-6 * job.estimatedSeconds + 1e-9);

    JobPanel panel(resources());
    std::vector<int> selected;
    QObject::connect(&panel, &JobPanel::setupSelected, [&](int i) { selected.push_back(i); });
    panel.showOutcome(*outcome);
    ASSERT_EQ(panel.setupCount(), static_cast<int>(job.setups.size()));
    EXPECT_EQ(panel.selectedSetup(), 0);
    ASSERT_FALSE(selected.empty());
    EXPECT_EQ(selected.back(), 0);
    auto* list = panel.findChild<QTreeWidget*>(QStringLiteral("setupList"));
    ASSERT_NE(list, nullptr);
    for (int row = 0; row < list->topLevelItemCount(); ++row) {
        const cam::Setup& s = job.setups[static_cast<std::size_t>(row)];
        EXPECT_EQ(list->topLevelItem(row)->text(0), QString::number(row + 1));
        EXPECT_EQ(list->topLevelItem(row)->text(1).toStdString(), s.name);
        if (s.kind == cam::Setup::Kind::Side)
            EXPECT_EQ(list->topLevelItem(row)->text(2), QStringLiteral("%1°").arg(std::lround(s.aDeg)));
        else
            EXPECT_EQ(list->topLevelItem(row)->text(2), QStringLiteral("end"));
    }
    // Stepping: the selection, the signal and the operations of the selected setup.
    const int last = panel.setupCount() - 1;
    EXPECT_TRUE(panel.selectSetup(last));
    EXPECT_EQ(panel.selectedSetup(), last);
    EXPECT_EQ(selected.back(), last);
    auto* ops = panel.findChild<QTreeWidget*>(QStringLiteral("operationList"));
    ASSERT_NE(ops, nullptr);
    EXPECT_EQ(ops->topLevelItemCount(), static_cast<int>(job.setups.back().operations.size()));
    EXPECT_EQ(ops->topLevelItem(0)->text(0).toStdString(), job.setups.back().operations.front().name);
    EXPECT_FALSE(panel.selectSetup(last + 1));
    EXPECT_FALSE(panel.selectSetup(-1));
    EXPECT_EQ(panel.selectedSetup(), last);
    // Totals and warnings.
    auto* summary = panel.findChild<QLabel*>(QStringLiteral("jobSummary"));
    ASSERT_NE(summary, nullptr);
    EXPECT_TRUE(summary->text().contains(QStringLiteral("%1 programs").arg(job.setups.size()))) << summary->text().toStdString();
    auto* warnings = panel.findChild<QListWidget*>(QStringLiteral("jobWarnings"));
    ASSERT_NE(warnings, nullptr);
    EXPECT_GE(warnings->count(), static_cast<int>(job.warnings.size()));

    panel.clearOutcome();
    EXPECT_EQ(panel.setupCount(), 0);
    EXPECT_EQ(panel.selectedSetup(), -1);
}

TEST(JobWorker, CancelEmitsCancelledAndNothingElse)
{
    test::qtTestApp();
    JobWorker worker;
    JobRecorder record(worker);
    JobRequest request = fastRequest();
    request.params = cam::JobParams{};  // the slow defaults: still running when the cancel comes
    auto progress = worker.run(demoPlan(), demoModel().string(), 1, request);
    progress->requestCancel();
    waitFor([&] { return !worker.busy(); });
    EXPECT_EQ(record.total(), 1u);
    EXPECT_EQ(record.cancelled, 1);

    // invalidate(): the plan changed; the running job delivers nothing.
    worker.run(demoPlan(), demoModel().string(), 2, request);
    worker.invalidate();
    EXPECT_FALSE(worker.busy());
    waitFor([] { return false; }, 500);
    EXPECT_EQ(record.total(), 1u);
}

TEST(JobExport, WritesThePlanProgramsAndJobJsonOrNothing)
{
    test::qtTestApp();
    const auto outcome = demoJob();
    ASSERT_NE(outcome, nullptr);
    test::TempDir tmp;
    const fs::path dir = tmp / "job";
    exportJobFolder(*outcome, dir);
    EXPECT_TRUE(fs::is_regular_file(dir / "job.json"));
    EXPECT_TRUE(fs::is_regular_file(dir / "setup-sheet.html"));
    EXPECT_TRUE(fs::is_regular_file(dir / "plan" / "plan.json"));
    std::size_t programs = 0;
    for (const auto& e : fs::directory_iterator(dir))
        if (e.path().extension() == gcode::fileExtension(outcome->request.dialect)) ++programs;
    EXPECT_EQ(programs, outcome->job.setups.size());
    // Nothing else beside it (the staging folder is gone).
    std::size_t entries = 0;
    for (const auto& e : fs::directory_iterator(tmp.path())) {
        (void)e;
        ++entries;
    }
    EXPECT_EQ(entries, 1u);
    // Again into the same folder: replaced, still complete.
    exportJobFolder(*outcome, dir);
    EXPECT_TRUE(fs::is_regular_file(dir / "plan" / "plan.json"));

    // GRBL 1.1 has no A axis: the side setups cannot be written, and nothing is.
    JobOutcome grbl = *outcome;
    grbl.request.dialect = gcode::Dialect::Grbl;
    const fs::path bad = tmp / "grbl";
    EXPECT_THROW(exportJobFolder(grbl, bad), core::InputError);
    EXPECT_FALSE(fs::exists(bad));
    entries = 0;
    for (const auto& e : fs::directory_iterator(tmp.path())) {
        (void)e;
        ++entries;
    }
    EXPECT_EQ(entries, 1u);
}

/// Sets an environment variable for the lifetime of the object.
struct ScopedEnv {
    std::string name, old;
    bool had = false;
    ScopedEnv(const char* n, const std::string& value) : name(n)
    {
        if (const char* v = std::getenv(n)) {
            had = true;
            old = v;
        }
        ::setenv(n, value.c_str(), 1);
    }
    ~ScopedEnv()
    {
        if (had) ::setenv(name.c_str(), old.c_str(), 1);
        else ::unsetenv(name.c_str());
    }
};

TEST(ToolpathsWorkspace, ScriptedScreenshotShowsTheSelectedSetupsToolpaths)
{
    if (std::getenv("DISPLAY") == nullptr) GTEST_SKIP() << "no display: run under xvfb-run -a";
    test::TempDir tmp;
    const fs::path png = tmp / "toolpaths.png";
    // The window needs a real GL context: xcb, not this process's offscreen platform.
    const ScopedEnv platform("QT_QPA_PLATFORM", "xcb");
    const ScopedEnv gl("LIBGL_ALWAYS_SOFTWARE", "1");
    const ScopedEnv res("FRESA_RESOURCES", resources().string());
    const std::string args = "gui --open '" + demoModel().string() +
                             "' --workspace toolpaths --run --plan-set axis-candidates=60 --plan-set side-directions=12"
                             " --plan-set taubin-iterations=0 --job-set grid-cell=0.75 --job-set rest-resolution=1"
                             " --job-set scallop=0.1 --job-set finish-sample-step=0.4 --setup 4 --size 1200x800"
                             " --screenshot '" + png.string() + "'";
    const test::RunResult r = test::runFresa(args, 150);
    ASSERT_EQ(r.exitCode, 0) << r.output;
    ASSERT_TRUE(fs::is_regular_file(png));
    const QImage image(QString::fromStdString(png.string()));
    ASSERT_FALSE(image.isNull());
    EXPECT_EQ(image.width(), 1200);
    // The finishing (operation 1) is drawn unlit and opaque, so its exact colour appears
    // in the view; the roughing (operation 0, half transparent over a grey-blue scene)
    // shows as strongly orange pixels, which nothing else in the scene is.
    int finishing = 0, orange = 0;
    const core::Rgba f = operationColour(1);
    for (int y = 0; y < image.height(); y += 2)
        for (int x = 0; x < image.width() * 2 / 3; x += 2) {  // the 3D view, left of the dock
            const QRgb p = image.pixel(x, y);
            if (std::abs(qRed(p) - f.r) + std::abs(qGreen(p) - f.g) + std::abs(qBlue(p) - f.b) < 24) ++finishing;
            if (qRed(p) > qGreen(p) + 40 && qGreen(p) > qBlue(p) + 30) ++orange;
        }
    // Setup 4 finishes a large chart (side-a120, chart 5) beside a little roughing: both show.
    EXPECT_GT(finishing, 8);
    EXPECT_GT(orange, 500);

}

} // namespace
} // namespace fresa::app
