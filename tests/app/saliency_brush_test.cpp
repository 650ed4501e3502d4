// SPDX-License-Identifier: GPL-3.0-or-later
// The saliency brush (seed A.3.3, Fig. A.6d): exactly the faces whose centroid is within
// the radius, erase restores the computed values, Apply writes one value per face and
// sets the Plan panel's saliency-file; on a real plan, painting through the view.
#include "gui/model_view.hpp"
#include "gui/plan_panel.hpp"
#include "gui/plan_worker.hpp"
#include "gui/saliency_brush.hpp"

#include "fresa/cam/plan.hpp"
#include "fresa/cam/saliency.hpp"
#include "fresa/core/error.hpp"
#include "fresa/core/io.hpp"
#include "fresa/core/progress.hpp"

#include "qt_test_app.hpp"
#include "test_support.hpp"

#include <QCoreApplication>
#include <QDoubleSpinBox>
#include <QElapsedTimer>
#include <QGuiApplication>
#include <QHBoxLayout>
#include <QPainter>
#include <QPushButton>

#include <cstdlib>
#include <filesystem>
#include <random>

namespace fresa::app {
namespace {

namespace fs = std::filesystem;

QApplication& app()
{
    static const bool once = [] {
        ModelView::installDefaultSurfaceFormat();
        return true;
    }();
    (void)once;
    return test::qtTestApp();
}

/// 10 x 10 small triangles in the plane z = 0 whose centroids are exactly (i, j, 0), face
/// index 10 j + i; computed saliency 0.01 (10 j + i) / 2 (all distinct, in [0, 0.5)).
struct Grid {
    core::Mesh mesh;
    std::vector<double> saliency;
};
Grid grid()
{
    Grid g;
    for (int j = 0; j < 10; ++j) {
        for (int i = 0; i < 10; ++i) {
            const auto v = static_cast<core::Index>(g.mesh.vertices.size());
            // Mean of the three: (i, j, 0) exactly (multiples of 1/4).
            g.mesh.vertices.push_back({i - 0.25, j - 0.25, 0.0});
            g.mesh.vertices.push_back({i + 0.5, j - 0.25, 0.0});
            g.mesh.vertices.push_back({i - 0.25, j + 0.5, 0.0});
            g.mesh.addTriangle(v, v + 1, v + 2);
            g.saliency.push_back(0.005 * (10 * j + i));
        }
    }
    return g;
}

std::uint32_t faceAt(int i, int j) { return static_cast<std::uint32_t>(10 * j + i); }

TEST(SaliencyBrush, FindsExactlyTheFacesWhoseCentroidIsWithinTheRadius)
{
    const Grid g = grid();
    const SaliencyBrush brush(g.mesh, g.saliency);
    ASSERT_EQ(brush.faceCount(), 100u);
    EXPECT_EQ(brush.centroid(faceAt(3, 7)), core::Vec3(3, 7, 0));
    // Radius 1 at a centroid: it and its 4 neighbours (distance exactly 1 counts).
    EXPECT_EQ(brush.facesWithin({5, 5, 0}, 1.0),
              (std::vector<std::uint32_t>{faceAt(5, 4), faceAt(4, 5), faceAt(5, 5), faceAt(6, 5), faceAt(5, 6)}));
    // Radius 1.5: the 3 x 3 block (diagonals at 1.414).
    EXPECT_EQ(brush.facesWithin({5, 5, 0}, 1.5).size(), 9u);
    EXPECT_EQ(brush.facesWithin({5, 5, 0}, 0.99), (std::vector<std::uint32_t>{faceAt(5, 5)}));
    // Above the plane: 0.8 away from (5, 5), sqrt(1.64) > 1 from its neighbours.
    EXPECT_EQ(brush.facesWithin({5, 5, 0.8}, 1.0), (std::vector<std::uint32_t>{faceAt(5, 5)}));
    // At a corner: only what is inside the mesh.
    EXPECT_EQ(brush.facesWithin({0, 0, 0}, 1.0), (std::vector<std::uint32_t>{faceAt(0, 0), faceAt(1, 0), faceAt(0, 1)}));
    // Outside the grid entirely, negative or NaN radius: nothing.
    EXPECT_TRUE(brush.facesWithin({50, 50, 0}, 3.0).empty());
    EXPECT_TRUE(brush.facesWithin({5, 5, 0}, -1.0).empty());
    EXPECT_TRUE(brush.facesWithin({5, 5, 0}, std::nan("")).empty());
    EXPECT_EQ(brush.facesWithin({5, 5, 0}, 100.0).size(), 100u);
    // Any point and radius: the same set as the definition, face by face.
    std::mt19937 rng(7);
    std::uniform_real_distribution<double> coord(-2.0, 11.0), radius(0.0, 4.0);
    for (int k = 0; k < 200; ++k) {
        const core::Vec3 c(coord(rng), coord(rng), 0.5 * coord(rng) - 2.0);
        const double r = radius(rng);
        std::vector<std::uint32_t> expected;
        for (std::uint32_t f = 0; f < 100; ++f)
            if ((brush.centroid(f) - c).squaredNorm() <= r * r) expected.push_back(f);
        ASSERT_EQ(brush.facesWithin(c, r), expected) << "centre " << c.transpose() << " radius " << r;
    }
}

TEST(SaliencyBrush, PaintRaisesToOneAndEraseRestoresTheComputedValue)
{
    const Grid g = grid();
    SaliencyBrush brush(g.mesh, g.saliency);
    EXPECT_EQ(brush.paint({5, 5, 0}, 1.0), 5u);
    EXPECT_EQ(brush.paintedCount(), 5u);
    EXPECT_EQ(brush.lastChanged().size(), 5u);
    for (std::uint32_t f = 0; f < 100; ++f) {
        const bool inside = (brush.centroid(f) - core::Vec3(5, 5, 0)).norm() <= 1.0;
        EXPECT_EQ(brush.painted(f), inside) << f;
        EXPECT_EQ(brush.values()[f], inside ? 1.0 : g.saliency[f]) << f;
    }
    // Overlapping dab: only the new faces count.
    EXPECT_EQ(brush.paint({5, 5, 0}, 1.5), 4u);
    EXPECT_EQ(brush.paintedCount(), 9u);
    // Erase the centre face only.
    EXPECT_EQ(brush.erase({5, 5, 0.5}, 0.6), 1u);
    EXPECT_FALSE(brush.painted(faceAt(5, 5)));
    EXPECT_EQ(brush.values()[faceAt(5, 5)], g.saliency[faceAt(5, 5)]);
    EXPECT_EQ(brush.values()[faceAt(4, 4)], 1.0);
    EXPECT_EQ(brush.erase({5, 5, 0.5}, 0.6), 0u);  // nothing painted there any more
    brush.clear();
    EXPECT_EQ(brush.paintedCount(), 0u);
    EXPECT_EQ(brush.lastChanged().size(), 8u);
    EXPECT_EQ(brush.values(), g.saliency);

    EXPECT_THROW(SaliencyBrush(g.mesh, std::vector<double>(99, 0.0)), core::InputError);
    std::vector<double> bad = g.saliency;
    bad[3] = 1.5;
    EXPECT_THROW(SaliencyBrush(g.mesh, bad), core::InputError);
}

TEST(SaliencyBrush, ApplyWritesOneValuePerFaceAndSetsTheSaliencyFile)
{
    app();
    const Grid g = grid();
    SaliencyBrush brush(g.mesh, g.saliency);
    brush.paint({2, 3, 0}, 1.2);
    test::TempDir dir;
    PlanPanel panel;
    std::vector<std::vector<ParamChange>> edits;
    panel.watch([&](const std::vector<ParamChange>& c) { edits.push_back(c); });
    int plans = 0;
    QObject::connect(&panel, &PlanPanel::planRequested, [&] { ++plans; });
    const fs::path file = panel.applySaliency(brush.values(), dir.path());
    ASSERT_FALSE(file.empty()) << panel.brushError().toStdString();
    EXPECT_EQ(file.parent_path(), dir.path());
    EXPECT_EQ(cam::readFaceSaliency(file, 100), brush.values());  // exactly, one per face
    EXPECT_EQ(panel.values().at("saliency-file"), file.string());
    EXPECT_EQ(panel.params().saliencyFile, file);
    EXPECT_EQ(plans, 1);
    ASSERT_EQ(edits.size(), 1u);
    EXPECT_EQ(edits[0][0].name, "saliency-file");
    EXPECT_EQ(edits[0][0].before, "");
    EXPECT_EQ(edits[0][0].after, file.string());
    // Each Apply is a new file, so a re-plan never reads a half-replaced one.
    const fs::path second = panel.applySaliency(brush.values(), dir.path());
    EXPECT_NE(second, file);
    EXPECT_TRUE(fs::exists(file));
    // Undo puts the old value back without a report; Reset forgets the file.
    panel.setQuietly("saliency-file", "");
    EXPECT_EQ(panel.values().count("saliency-file"), 0u);
    EXPECT_TRUE(panel.params().saliencyFile.empty());
    // A value outside [0, 1] is refused and nothing changes.
    std::vector<double> bad(100, 2.0);
    EXPECT_TRUE(panel.applySaliency(bad, dir.path()).empty());
    EXPECT_FALSE(panel.brushError().isEmpty());
    EXPECT_EQ(plans, 2);
}

TEST(SaliencyBrush, GridMatchesTheDefinitionOnTheKitten)
{
    FRESA_REQUIRE_SHARED_MESHES(dir);
    const core::Mesh kitten = core::readMesh(dir / "kitten.obj");
    const SaliencyBrush brush(kitten, std::vector<double>(kitten.faceCount(), 0.25));
    std::mt19937 rng(3);
    std::uniform_int_distribution<std::size_t> pick(0, kitten.faceCount() - 1);
    const core::Vec3 size = kitten.bounds().size();
    for (const double r : {0.01 * size.maxCoeff(), 0.05 * size.maxCoeff(), 0.2 * size.maxCoeff()}) {
        const core::Vec3 c = brush.centroid(pick(rng));
        std::vector<std::uint32_t> expected;
        for (std::uint32_t f = 0; f < brush.faceCount(); ++f)
            if ((brush.centroid(f) - c).squaredNorm() <= r * r) expected.push_back(f);
        EXPECT_FALSE(expected.empty());
        EXPECT_EQ(brush.facesWithin(c, r), expected) << "radius " << r;
    }
}

/// The view's brush on a real plan of moai, painted at pixels through the picker; saves
/// /tmp/brush.png. Needs GL: run under xvfb-run with QT_QPA_PLATFORM=xcb.
TEST(SaliencyBrush, PaintingThroughTheViewScreenshot)
{
    app();
    if (std::getenv("DISPLAY") == nullptr || QGuiApplication::platformName() != QStringLiteral("xcb"))
        GTEST_SKIP() << "needs QT_QPA_PLATFORM=xcb under xvfb-run -a";
    FRESA_REQUIRE_SHARED_MESHES(dir);
    PlanOutcome outcome;
    outcome.params = cam::PlanParams{};
    cam::setPlanParameter(outcome.params, "axis-candidates", "60");
    cam::setPlanParameter(outcome.params, "side-directions", "12");
    cam::setPlanParameter(outcome.params, "taubin-iterations", "50");
    core::NullProgress quiet;
    outcome.plan = cam::runPlan(core::readMesh(dir / "moai.obj"), outcome.params, quiet);
    outcome.segmentation = cam::segmentationMesh(outcome.plan);

    QWidget window;
    window.resize(1400, 860);
    auto* layout = new QHBoxLayout(&window);
    auto* view = new ModelView(&window);
    auto* panel = new PlanPanel(&window);
    panel->setFixedWidth(430);
    layout->addWidget(view, 1);
    layout->addWidget(panel);
    // The window's wiring (see the report to the lead: MainWindow does the same).
    QObject::connect(panel, &PlanPanel::colouringChanged, view, &ModelView::setSaliencyColouring);
    QObject::connect(panel, &PlanPanel::brushToggled, view, &ModelView::setBrushActive);
    QObject::connect(panel, &PlanPanel::brushRadiusChanged, view, &ModelView::setBrushRadius);
    QObject::connect(panel, &PlanPanel::brushEraseToggled, view, &ModelView::setBrushErasing);
    QObject::connect(view, &ModelView::brushPainted, panel, &PlanPanel::setBrushPainted);
    const cam::Stock stock = outcome.params.prepare.stock();
    view->setScene(ModelView::Scene::Plan);
    view->setPlan(outcome.segmentation, outcome.plan.fit.centre, outcome.plan.axis.axis, stock.diameter, stock.length);
    panel->showOutcome(outcome);
    window.show();
    QElapsedTimer t;
    t.start();
    while (t.elapsed() < 400) QCoreApplication::processEvents(QEventLoop::AllEvents, 20);
    view->setDirection(ModelView::Direction::Front);
    auto* brushButton = panel->findChild<QPushButton*>(QStringLiteral("brushButton"));
    ASSERT_NE(brushButton, nullptr);
    ASSERT_TRUE(brushButton->isEnabled());
    brushButton->setChecked(true);
    EXPECT_TRUE(view->brushActive());
    EXPECT_TRUE(panel->saliencyView());
    ASSERT_NE(view->saliencyBrush(), nullptr);
    auto* radius = panel->findChild<QDoubleSpinBox*>(QStringLiteral("brushRadius"));
    ASSERT_NE(radius, nullptr);
    radius->setValue(4.0);
    EXPECT_EQ(view->brushRadius(), 4.0);
    view->grabView();

    // A stroke across the middle of the view: every dab lands on the surface.
    const double ratio = view->devicePixelRatioF();
    const int w = static_cast<int>(view->width() * ratio), h = static_cast<int>(view->height() * ratio);
    std::size_t painted = 0;
    int hits = 0;
    for (int k = -4; k <= 4; ++k) {
        const auto n = view->brushAtPixel(w / 2 + k * w / 40, h / 2 + k * h / 60, false);
        if (n) {
            ++hits;
            painted += *n;
        }
    }
    EXPECT_GE(hits, 7);
    EXPECT_GT(painted, 0u);
    EXPECT_EQ(view->saliencyBrush()->paintedCount(), painted);
    // The picked point is on the surface: the dab's faces are near it.
    const auto at = view->pickPlanPoint(w / 2, h / 2);
    ASSERT_TRUE(at.has_value());
    EXPECT_FALSE(view->saliencyBrush()->facesWithin(*at, 1.0).empty());
    // Nothing under a corner pixel.
    EXPECT_FALSE(view->pickPlanPoint(2, 2).has_value());
    t.restart();
    while (t.elapsed() < 300) QCoreApplication::processEvents(QEventLoop::AllEvents, 20);
    QImage image = window.grab().toImage().convertToFormat(QImage::Format_RGB32);
    {
        QPainter painter(&image);
        painter.drawImage(view->mapTo(&window, QPoint(0, 0)), view->grabView().scaled(view->size()));
    }
    ASSERT_TRUE(image.save(QStringLiteral("/tmp/brush.png")));

    // Apply: a file of one value per face of the segmentation mesh, painted ones at 1.
    int plans = 0;
    QObject::connect(panel, &PlanPanel::planRequested, [&] { ++plans; });
    test::TempDir out;
    const fs::path file = panel->applySaliency(view->saliencyBrush()->values(), out.path());
    ASSERT_FALSE(file.empty());
    const auto values = cam::readFaceSaliency(file, outcome.segmentation.faceCount());
    std::size_t ones = 0;
    for (std::size_t f = 0; f < values.size(); ++f) {
        if (view->saliencyBrush()->painted(f)) {
            EXPECT_EQ(values[f], 1.0);
            ++ones;
        } else {
            EXPECT_EQ(values[f], outcome.segmentation.faceAttr.scalar[f]);
        }
    }
    EXPECT_EQ(ones, painted);
    EXPECT_EQ(plans, 1);
    // The re-plan with the file runs (the window does this on planRequested).
    const cam::PlanParams again = panel->params();
    EXPECT_EQ(again.saliencyFile, file);
}

} // namespace
} // namespace fresa::app
