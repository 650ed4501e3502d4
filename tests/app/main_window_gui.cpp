// SPDX-License-Identifier: GPL-3.0-or-later
// The Plan workspace in the real window (needs a display: ctest runs it under xvfb-run):
// plan, legend, Cancel keeping the previous result, a new model dropping a stale plan.
#include "gui/compose_panel.hpp"
#include "gui/main_window.hpp"
#include "gui/mesh_loader.hpp"
#include "gui/model_view.hpp"
#include "gui/plan_panel.hpp"

#include "fresa/core/io.hpp"

#include "test_shapes.hpp"
#include "test_support.hpp"
#include "window_test_app.hpp"

#include <QAction>
#include <QApplication>
#include <QImage>
#include <QElapsedTimer>
#include <QPushButton>
#include <QToolButton>
#include <QTreeWidget>

#include <filesystem>
#include <functional>

namespace fresa::app {
namespace {

QApplication& app() { return test::windowTestApp(); }

using test::waitUntil;

void settle(int ms)
{
    QElapsedTimer timer;
    timer.start();
    while (timer.elapsed() < ms) QCoreApplication::processEvents(QEventLoop::AllEvents, 20);
}

struct Events {
    int models = 0, plans = 0, failures = 0, cancels = 0;
    explicit Events(MainWindow& w)
    {
        QObject::connect(&w, &MainWindow::modelShown, [this](const QString&) { ++models; });
        QObject::connect(&w, &MainWindow::planShown, [this] { ++plans; });
        QObject::connect(&w, &MainWindow::planFailed, [this](const QString&) { ++failures; });
        QObject::connect(&w, &MainWindow::planCancelled, [this] { ++cancels; });
    }
};

TEST(PlanWorkspace, PlansCancelsKeepingTheResultAndDropsItForANewModel)
{
    FRESA_REQUIRE_SHARED_MESHES(dir);
    app();
    MainWindow window(/*interactive=*/false);
    window.resize(1200, 800);
    window.show();
    Events events(window);
    auto* legend = window.findChild<QTreeWidget*>(QStringLiteral("chartLegend"));
    auto* view = window.findChild<ModelView*>();
    auto* planButton = window.findChild<QPushButton*>(QStringLiteral("planButton"));
    ASSERT_NE(legend, nullptr);
    ASSERT_NE(view, nullptr);
    ASSERT_NE(planButton, nullptr);
    EXPECT_FALSE(planButton->isEnabled());  // no model yet

    window.openFile(QString::fromStdString((dir / "moai.obj").string()));
    ASSERT_TRUE(waitUntil([&] { return events.models == 1; }));
    EXPECT_TRUE(planButton->isEnabled());
    window.setWorkspace(MainWindow::Workspace::Plan);
    PlanPanel* panel = window.planPanel();
    panel->setValue("axis-candidates", "200");
    panel->setValue("side-directions", "24");
    panel->setValue("taubin-iterations", "100");
    planButton->click();
    EXPECT_TRUE(window.planning());
    EXPECT_FALSE(planButton->isEnabled());
    ASSERT_TRUE(waitUntil([&] { return events.plans == 1; }));
    EXPECT_EQ(events.failures, 0);
    EXPECT_TRUE(view->hasPlan());
    const int charts = legend->topLevelItemCount();
    EXPECT_GE(charts, 3);
    EXPECT_TRUE(planButton->isEnabled());

    // A slow plan (the seed's defaults), cancelled from the status bar: the app stays
    // usable and the first plan stays on screen.
    panel->resetToDefaults();
    window.startPlan();
    ASSERT_TRUE(window.planning());
    QToolButton* cancel = nullptr;
    for (QToolButton* b : window.findChildren<QToolButton*>())
        if (b->text() == QStringLiteral("Cancel") && b->isVisible()) cancel = b;
    ASSERT_NE(cancel, nullptr);
    cancel->click();
    ASSERT_TRUE(waitUntil([&] { return events.cancels == 1; }));
    EXPECT_FALSE(window.planning());
    EXPECT_EQ(events.plans, 1);
    EXPECT_TRUE(view->hasPlan());
    EXPECT_EQ(legend->topLevelItemCount(), charts);
    EXPECT_TRUE(planButton->isEnabled());

    // A plan running when another model is opened is stale: dropped, and the old plan
    // goes with its model.
    window.startPlan();
    ASSERT_TRUE(window.planning());
    window.openFile(QString::fromStdString((dir / "3holes.obj").string()));
    ASSERT_TRUE(waitUntil([&] { return events.models == 2; }));
    settle(1500);
    EXPECT_EQ(events.plans, 1);
    EXPECT_FALSE(window.planning());
    EXPECT_FALSE(view->hasPlan());
    EXPECT_EQ(legend->topLevelItemCount(), 0);
    EXPECT_TRUE(planButton->isEnabled());
}

TEST(PlanWorkspace, ComputeSetupsStepsThroughEachSetupsStockAndTarget)
{
    app();
    const test::TempDir temp;
    const std::filesystem::path file = temp / "block.stl";
    core::writeMesh(test::boxMesh(core::Vec3(0, 0, 0), core::Vec3(40, 24, 18)), file);
    MainWindow window(/*interactive=*/false);
    window.resize(1200, 800);
    window.show();
    Events events(window);
    int setupsShown = 0;
    QObject::connect(&window, &MainWindow::fabricationShown, [&] { ++setupsShown; });
    window.openFile(QString::fromStdString(file.string()));
    ASSERT_TRUE(waitUntil([&] { return events.models == 1; }));
    for (const auto& [name, value] : std::vector<std::pair<std::string, std::string>>{
             {"axis-candidates", "60"}, {"side-directions", "12"}, {"taubin-iterations", "0"},
             // A small part in a small stock: few height-field nodes for the booleans.
             {"model-height", "16"}, {"stock-diameter", "24"}, {"stock-length", "30"}})
        ASSERT_TRUE(window.planPanel()->setValue(name, value)) << name;
    auto* setupsButton = window.planPanel()->findChild<QPushButton*>(QStringLiteral("setupsButton"));
    ASSERT_NE(setupsButton, nullptr);
    EXPECT_FALSE(setupsButton->isEnabled());  // no plan yet
    window.setWorkspace(MainWindow::Workspace::Plan);
    window.startPlan();
    ASSERT_TRUE(waitUntil([&] { return events.plans == 1 || events.failures > 0; }));
    ASSERT_EQ(events.failures, 0);
    ASSERT_TRUE(setupsButton->isEnabled());
    setupsButton->click();
    ASSERT_TRUE(waitUntil([&] { return setupsShown == 1; }));
    ASSERT_NE(window.fabrication(), nullptr);
    const auto& setups = window.fabrication()->fabrication.setups;
    ASSERT_GE(setups.size(), 3u);  // sides, then the two ends
    EXPECT_EQ(window.planPanel()->setupCount(), static_cast<int>(setups.size()));
    // Stepping through the order: each setup's stock and target replace the model.
    EXPECT_FALSE(window.view()->setupPreviewShown());
    for (int k = 0; k < static_cast<int>(setups.size()); ++k) {
        ASSERT_TRUE(window.planPanel()->selectSetup(k));
        EXPECT_TRUE(window.view()->setupPreviewShown()) << k;
        EXPECT_GT(setups[static_cast<std::size_t>(k)].stock.faceCount(), 0u);
    }
    ASSERT_TRUE(window.planPanel()->selectSetup(0));
    if (const QByteArray shots = qgetenv("FRESA_SCREENSHOT_DIR"); !shots.isEmpty()) {
        settle(500);
        window.grabWindow().save(QString::fromLocal8Bit(shots) + QStringLiteral("/plan-setup.png"));
    }
    EXPECT_FALSE(window.planPanel()->selectSetup(static_cast<int>(setups.size())));
    ASSERT_TRUE(window.planPanel()->selectSetup(-1));
    EXPECT_FALSE(window.view()->setupPreviewShown());
    // A new plan drops the setups of the old one.
    ASSERT_TRUE(window.planPanel()->selectSetup(0));
    window.startPlan();
    ASSERT_TRUE(waitUntil([&] { return events.plans == 2 || events.failures > 0; }));
    EXPECT_EQ(window.fabrication(), nullptr);
    EXPECT_EQ(window.planPanel()->setupCount(), 0);
    EXPECT_FALSE(window.view()->setupPreviewShown());
}

TEST(ComposeWorkspace, ACharacterOpensInComposeAndAComposedFigurineGoesToPlan)
{
    const std::filesystem::path character = "/usr/share/assimp/models/X/Testwuson.X";
    if (!std::filesystem::exists(character)) GTEST_SKIP() << character << " is missing (assimp-testmodels)";
    app();
    MainWindow window(/*interactive=*/false);
    window.resize(1200, 800);
    window.show();
    Events events(window);
    // The mode bar starts at Model; Compose comes before it.
    auto* composeMode = window.findChild<QAction*>(QStringLiteral("workspace-compose"));
    ASSERT_NE(composeMode, nullptr);
    EXPECT_EQ(window.workspace(), MainWindow::Workspace::Model);
    EXPECT_FALSE(composeMode->isChecked());
    // A rigged character is not a mesh to plan: it opens in the Compose workspace.
    window.openFile(QString::fromStdString(character.string()));
    EXPECT_EQ(window.workspace(), MainWindow::Workspace::Compose);
    EXPECT_TRUE(composeMode->isChecked());
    ASSERT_TRUE(waitUntil([&] { return window.composePanel()->characterCount() == 1; }));
    EXPECT_EQ(events.models, 0);
    EXPECT_EQ(window.model(), nullptr);
    // What Send to Plan delivers becomes the model, as if opened, in the Plan workspace.
    const core::Mesh figurine = test::boxMesh(core::Vec3(0, 0, 0), core::Vec3(2, 3, 5));
    window.showComposedModel(figurine, QStringLiteral("Testwuson_composed"));
    ASSERT_TRUE(waitUntil([&] { return events.models == 1; }));
    EXPECT_EQ(window.workspace(), MainWindow::Workspace::Plan);
    ASSERT_NE(window.model(), nullptr);
    EXPECT_TRUE(window.model()->path.endsWith(QStringLiteral("Testwuson_composed.stl")));
    EXPECT_EQ(window.model()->mesh.faceCount(), figurine.faceCount());
    EXPECT_TRUE(window.planPanel()->findChild<QPushButton*>(QStringLiteral("planButton"))->isEnabled());
}

} // namespace
} // namespace fresa::app
