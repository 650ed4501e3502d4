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
#include "gui/plan_panel.hpp"

#include "fresa/core/hash.hpp"

#include "test_support.hpp"
#include "window_test_app.hpp"

#include <QApplication>
#include <QDoubleSpinBox>
#include <QElapsedTimer>
#include <QSpinBox>
#include <QUndoStack>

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
