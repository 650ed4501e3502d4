// SPDX-License-Identifier: GPL-3.0-or-later
// Projects and undo in the real window (needs a display: ctest runs it under xvfb-run):
// parameter edits are undo steps (merged while typing one value, a Reset is one step); a
// project saved with a plan and toolpaths reopens in a new window with the same panels, the
// same workspace and the same plan and toolpaths (fingerprints equal); a broken or newer
// project file changes nothing.
#include "gui/job_panel.hpp"
#include "gui/machine_panel.hpp"
#include "gui/main_window.hpp"
#include "gui/model_view.hpp"
#include "gui/check_panel.hpp"
#include "gui/mesh_loader.hpp"
#include "gui/plan_panel.hpp"
#include "gui/simulate_panel.hpp"

#include "fresa/core/hash.hpp"

#include "test_support.hpp"
#include "window_test_app.hpp"

#include <QApplication>
#include <QDoubleSpinBox>
#include <QElapsedTimer>
#include <QSpinBox>
#include <QUndoStack>

#include <algorithm>

#include <filesystem>
#include <fstream>
#include <functional>

namespace fresa::app {
namespace {

namespace fs = std::filesystem;

QApplication& app() { return test::windowTestApp(); }

using test::waitUntil;

fs::path demoModel() { return test::sourceDir() / "resources" / "demo" / "figurine.stl"; }

/// Small parameters: the demo figurine plans and gets its toolpaths in seconds.
void fastParameters(MainWindow& w)
{
    for (const auto& [name, value] : std::vector<std::pair<std::string, std::string>>{
             {"axis-candidates", "60"}, {"side-directions", "12"}, {"taubin-iterations", "0"}})
        ASSERT_TRUE(w.planPanel()->setValue(name, value)) << name;
    for (const auto& [name, value] : std::vector<std::pair<std::string, std::string>>{
             {"grid-cell", "0.75"}, {"rest-resolution", "1"}, {"scallop", "0.1"}, {"finish-sample-step", "0.4"}})
        ASSERT_TRUE(w.jobPanel()->setValue(name, value)) << name;
}

std::string slurp(const fs::path& p)
{
    std::ifstream in(p, std::ios::binary);
    return {std::istreambuf_iterator<char>(in), {}};
}

TEST(Undo, ParameterEditsAreStepsTypingMergesAndResetIsOneStep)
{
    app();
    MainWindow window(/*interactive=*/false);
    window.show();
    bool shown = false;
    QObject::connect(&window, &MainWindow::modelShown, [&](const QString&) { shown = true; });
    window.openFile(QString::fromStdString(demoModel().string()));
    ASSERT_TRUE(waitUntil([&] { return shown; }));
    QUndoStack* undo = window.undoStack();
    EXPECT_EQ(undo->count(), 0);
    EXPECT_FALSE(window.projectModified());

    auto* diameter = qobject_cast<QDoubleSpinBox*>(window.planPanel()->editor("stock-diameter"));
    ASSERT_NE(diameter, nullptr);
    const double original = diameter->value();
    // Stepping one value three times in a row is one undo step.
    diameter->setValue(original + 1);
    diameter->setValue(original + 2);
    diameter->setValue(original + 3);
    EXPECT_EQ(undo->count(), 1);
    EXPECT_TRUE(window.projectModified());
    // Another parameter is another step.
    auto* candidates = qobject_cast<QSpinBox*>(window.planPanel()->editor("axis-candidates"));
    ASSERT_NE(candidates, nullptr);
    candidates->setValue(123);
    EXPECT_EQ(undo->count(), 2);
    // A machine pick in the Toolpaths panel too.
    auto* grid = qobject_cast<QDoubleSpinBox*>(window.jobPanel()->editor("grid-cell"));
    ASSERT_NE(grid, nullptr);
    const double gridBefore = grid->value();
    grid->setValue(gridBefore * 2);
    EXPECT_EQ(undo->count(), 3);

    undo->undo();
    EXPECT_EQ(grid->value(), gridBefore);
    undo->undo();
    EXPECT_EQ(window.planPanel()->values().at("axis-candidates"), "2000");
    undo->undo();
    EXPECT_EQ(diameter->value(), original);
    EXPECT_FALSE(window.projectModified());  // back where it was opened
    undo->redo();
    EXPECT_EQ(diameter->value(), original + 3);
    EXPECT_EQ(undo->count(), 3);  // undone steps stay for redo; nothing new was pushed

    // Reset: one step for every value it moved; undo brings all of them back.
    undo->redo();
    ASSERT_EQ(candidates->value(), 123);
    window.planPanel()->resetToDefaults();
    EXPECT_EQ(undo->index(), 3);
    EXPECT_EQ(diameter->value(), original);
    EXPECT_EQ(candidates->value(), 2000);
    undo->undo();
    EXPECT_EQ(diameter->value(), original + 3);
    EXPECT_EQ(candidates->value(), 123);
}

TEST(Project, SaveAndReopenGivesTheSameParametersWorkspacePlanAndToolpaths)
{
    app();
    const test::TempDir temp;
    const fs::path file = temp / "figurine.fresa";
    std::map<std::string, std::string> planValues, jobValues;
    std::size_t setups = 0;
    {
        MainWindow window(/*interactive=*/false);
        window.resize(1200, 800);
        window.show();
        int jobs = 0, failures = 0;
        QString why;
        bool shown = false;
        QObject::connect(&window, &MainWindow::modelShown, [&](const QString&) { shown = true; });
        QObject::connect(&window, &MainWindow::jobShown, [&] { ++jobs; });
        QObject::connect(&window, &MainWindow::jobFailed, [&](const QString& m) { ++failures; why = m; });
        QObject::connect(&window, &MainWindow::planFailed, [&](const QString& m) { ++failures; why = m; });
        window.openFile(QString::fromStdString(demoModel().string()));
        ASSERT_TRUE(waitUntil([&] { return shown; }));
        fastParameters(window);
        ASSERT_TRUE(window.jobPanel()->setValue("material", "mdf"));
        window.startJob();
        ASSERT_TRUE(waitUntil([&] { return jobs == 1 || failures > 0; }));
        ASSERT_EQ(failures, 0) << why.toStdString();
        setups = window.job()->job.setups.size();
        // Changed after the job: the panel shows it, the results keep what they ran with.
        ASSERT_TRUE(window.planPanel()->setValue("scales", "3"));
        window.setWorkspace(MainWindow::Workspace::Toolpaths);
        EXPECT_TRUE(window.projectModified());
        ASSERT_EQ(window.saveProject(QString::fromStdString(file.string())), QString());
        EXPECT_FALSE(window.projectModified());
        EXPECT_EQ(window.projectFile().toStdString(), file.string());
        planValues = window.planPanel()->values();
        jobValues = window.jobPanel()->values();
    }
    ASSERT_TRUE(fs::exists(file));
    const fs::path results = file.string() + ".d";
    EXPECT_TRUE(fs::exists(results / "job" / "job.json"));
    EXPECT_TRUE(fs::exists(results / "job" / "plan" / "plan.json"));
    const std::string savedText = slurp(file);

    MainWindow window(/*interactive=*/false);
    window.resize(1200, 800);
    window.show();
    bool restored = false, same = false;
    QString notes;
    QObject::connect(&window, &MainWindow::projectRestored, [&](bool s, const QString& n) {
        restored = true;
        same = s;
        notes = n;
    });
    window.openFile(QString::fromStdString(file.string()));
    ASSERT_TRUE(waitUntil([&] { return restored; }));
    EXPECT_TRUE(same) << notes.toStdString();
    EXPECT_EQ(window.planPanel()->values(), planValues);
    EXPECT_EQ(window.jobPanel()->values(), jobValues);
    EXPECT_EQ(window.planPanel()->values().at("scales"), "3");
    EXPECT_EQ(window.workspace(), MainWindow::Workspace::Toolpaths);
    ASSERT_NE(window.job(), nullptr);
    EXPECT_EQ(window.job()->job.setups.size(), setups);
    EXPECT_EQ(window.job()->request.params.material, "mdf");
    EXPECT_FALSE(window.projectModified());
    EXPECT_EQ(window.undoStack()->count(), 0);
    // The Machine workspace sends the saved job folder.
    EXPECT_EQ(window.machinePanel()->jobFolder().toStdString(), (results / "job").string());
    // Saving the unchanged project again writes the same project file.
    ASSERT_EQ(window.saveProject(QString::fromStdString(file.string())), QString());
    EXPECT_EQ(slurp(file), savedText);
}

TEST(Project, TheVerificationAndTheUnitsChoiceComeBackWithTheProject)
{
    app();
    const test::TempDir temp;
    const fs::path file = temp / "figurine.fresa";
    std::shared_ptr<const VerifyOutcome> saved;
    double extentAsRead = 0;
    {
        MainWindow window(/*interactive=*/false);
        window.resize(1200, 800);
        window.show();
        bool shown = false, verified = false;
        int jobs = 0;
        QString failure;
        QObject::connect(&window, &MainWindow::modelShown, [&](const QString&) { shown = true; });
        QObject::connect(&window, &MainWindow::jobShown, [&] { ++jobs; });
        QObject::connect(&window, &MainWindow::jobFailed, [&](const QString& m) { failure = m; });
        QObject::connect(&window, &MainWindow::planFailed, [&](const QString& m) { failure = m; });
        QObject::connect(window.simulatePanel(), &SimulatePanel::verified, [&] { verified = true; });
        QObject::connect(window.simulatePanel(), &SimulatePanel::verifyFailed, [&](const QString& m) { failure = m; });
        window.openFile(QString::fromStdString(demoModel().string()));
        ASSERT_TRUE(waitUntil([&] { return shown; }));
        extentAsRead = window.model()->mesh.bounds().size().maxCoeff();
        // STL has no units: read as cm, the model is ten times larger.
        ASSERT_TRUE(window.checkPanel()->chooseUnit(core::Unit::Centimetre));
        EXPECT_NEAR(window.model()->mesh.bounds().size().maxCoeff(),
                    10 * extentAsRead, 1e-9 * extentAsRead);
        fastParameters(window);
        window.startJob();
        ASSERT_TRUE(waitUntil([&] { return jobs == 1 || !failure.isEmpty(); }));
        ASSERT_TRUE(failure.isEmpty()) << failure.toStdString();
        SimulatePanel* sim = window.simulatePanel();
        ASSERT_TRUE(sim->setValue("resolution", "0.5"));
        sim->verify();
        ASSERT_TRUE(waitUntil([&] { return verified || !failure.isEmpty(); }));
        ASSERT_TRUE(failure.isEmpty()) << failure.toStdString();
        saved = sim->verification();
        ASSERT_NE(saved, nullptr);
        EXPECT_TRUE(window.projectModified());
        ASSERT_EQ(window.saveProject(QString::fromStdString(file.string())), QString());
    }
    const fs::path verifyDir = fs::path(file.string() + ".d") / "verify";
    for (const char* name : {"verify.json", "simulated.stl", "deviation.ply", "report.html", "deviation.png"})
        EXPECT_TRUE(fs::exists(verifyDir / name)) << name;
    EXPECT_NE(slurp(file).find("\"units\": \"cm\""), std::string::npos);

    const auto reopen = [&](MainWindow& window, bool& same, QString& notes) {
        window.resize(1200, 800);
        window.show();
        bool restored = false;
        QObject::connect(&window, &MainWindow::projectRestored, [&](bool s, const QString& n) {
            restored = true;
            same = s;
            notes = n;
        });
        window.openFile(QString::fromStdString(file.string()));
        return waitUntil([&] { return restored; });
    };
    {
        MainWindow window(/*interactive=*/false);
        bool same = false;
        QString notes;
        ASSERT_TRUE(reopen(window, same, notes));
        EXPECT_TRUE(same) << notes.toStdString();
        EXPECT_EQ(window.checkPanel()->chosenUnit(), core::Unit::Centimetre);
        EXPECT_NEAR(window.model()->mesh.bounds().size().maxCoeff(),
                    10 * extentAsRead, 1e-9 * extentAsRead);
        SimulatePanel* sim = window.simulatePanel();
        ASSERT_TRUE(waitUntil([&] { return sim->verification() != nullptr; }));
        const cam::VerifyResult& a = saved->result;
        const cam::VerifyResult& b = sim->verification()->result;
        EXPECT_EQ(b.passed, a.passed);
        EXPECT_EQ(b.moves, a.moves);
        EXPECT_NEAR(b.reachableWithinShare, a.reachableWithinShare, 1e-6);
        EXPECT_NEAR(b.maxGouge, a.maxGouge, 1e-6);
        EXPECT_EQ(b.findingCounts, a.findingCounts);
        EXPECT_EQ(b.findings.size(), a.findings.size());
        EXPECT_EQ(b.deviation, a.deviation);  // bit for bit, so the map is the same
        EXPECT_EQ(sim->verification()->partDeviation.size(), b.simulated.vertexCount());
        EXPECT_EQ(sim->verifyParams().resolution, 0.5);
        EXPECT_FALSE(window.projectModified());  // read back, not computed
    }
    // A verify.json edited after saving is shown, and the difference is reported.
    {
        std::string text = slurp(verifyDir / "verify.json");
        const auto at = text.find("\"notes\": [");
        ASSERT_NE(at, std::string::npos);
        text.insert(at + 10, "\"edited by hand\"" + std::string(text.compare(at + 10, 1, "]") == 0 ? "" : ", "));
        std::ofstream(verifyDir / "verify.json", std::ios::binary) << text;
        MainWindow window(/*interactive=*/false);
        bool same = true;
        QString notes;
        ASSERT_TRUE(reopen(window, same, notes));
        EXPECT_FALSE(same);
        EXPECT_TRUE(notes.contains(QStringLiteral("changed after saving"))) << notes.toStdString();
        ASSERT_TRUE(waitUntil([&] { return window.simulatePanel()->verification() != nullptr; }));
        const auto& restoredNotes = window.simulatePanel()->verification()->result.notes;
        EXPECT_NE(std::find(restoredNotes.begin(), restoredNotes.end(), "edited by hand"), restoredNotes.end());
    }
}

TEST(Project, ABrokenOrNewerProjectFileChangesNothing)
{
    app();
    const test::TempDir temp;
    MainWindow window(/*interactive=*/false);
    window.show();
    bool shown = false;
    QStringList failures;
    QObject::connect(&window, &MainWindow::modelShown, [&](const QString&) { shown = true; });
    QObject::connect(&window, &MainWindow::openFailed, [&](const QString&, const QString& m) { failures << m; });
    window.openFile(QString::fromStdString(demoModel().string()));
    ASSERT_TRUE(waitUntil([&] { return shown; }));
    ASSERT_TRUE(window.planPanel()->setValue("axis-candidates", "77"));
    const auto before = window.planPanel()->values();
    const int steps = window.undoStack()->count();

    const fs::path broken = temp / "broken.fresa";
    std::ofstream(broken) << "{\"format\": \"fresa-project\", \"version\": 1, \"model\": ";
    window.openFile(QString::fromStdString(broken.string()));
    const fs::path newer = temp / "newer.fresa";
    std::ofstream(newer) << R"({"format": "fresa-project", "version": 99, "model": {"path": "x.obj"}})";
    window.openFile(QString::fromStdString(newer.string()));
    ASSERT_EQ(failures.size(), 2);
    EXPECT_TRUE(failures[0].contains(QStringLiteral("broken.fresa"))) << failures[0].toStdString();
    EXPECT_TRUE(failures[0].contains(QStringLiteral("broken JSON"))) << failures[0].toStdString();
    EXPECT_TRUE(failures[1].contains(QStringLiteral("newer Fresa"))) << failures[1].toStdString();
    EXPECT_EQ(window.planPanel()->values(), before);
    EXPECT_EQ(window.undoStack()->count(), steps);
    EXPECT_TRUE(window.projectFile().isEmpty());
    // A save to a folder that does not exist fails with a message and writes nothing.
    const QString error = window.saveProject(QString::fromStdString((temp / "no" / "such" / "p.fresa").string()));
    EXPECT_FALSE(error.isEmpty());
    EXPECT_FALSE(fs::exists(temp / "no"));
}

} // namespace
} // namespace fresa::app
