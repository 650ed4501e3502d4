// SPDX-License-Identifier: GPL-3.0-or-later
#include "test_support.hpp"

#include "fresa/cam/hull.hpp"
#include "fresa/cam/plan.hpp"
#include "fresa/core/demo_model.hpp"
#include "fresa/core/error.hpp"
#include "fresa/core/io.hpp"

#include <gtest/gtest.h>

#include <algorithm>

namespace {

using namespace fresa;

core::Mesh smallFigurine()
{
    core::DemoFigurineParams p;
    p.segments = 32;
    p.rings = 40;
    return core::makeDemoFigurine(p);
}

cam::PlanParams fastParams()
{
    cam::PlanParams p;
    p.prepare.taubinIterations = 20;
    p.axis.candidates = 200;
    p.visibility.sideDirections = 24;
    return p;
}

TEST(Plan, ParametersOfEveryStepAreReachableByName)
{
    cam::PlanParams p;
    EXPECT_TRUE(cam::setPlanParameter(p, "model-height", "70"));
    EXPECT_TRUE(cam::setPlanParameter(p, "axis-candidates", "500"));
    EXPECT_TRUE(cam::setPlanParameter(p, "side-directions", "60"));
    EXPECT_TRUE(cam::setPlanParameter(p, "smoothing-steps", "3"));
    EXPECT_FALSE(cam::setPlanParameter(p, "no-such-thing", "1"));
    EXPECT_THROW(cam::setPlanParameter(p, "stock-diameter", "-5"), core::UsageError);
    EXPECT_EQ(p.prepare.modelHeight, 70.0);
    EXPECT_EQ(p.axis.candidates, 500);
    EXPECT_EQ(p.visibility.sideDirections, 60);
    const auto values = cam::planParameterValues(p);
    EXPECT_EQ(values.at("model-height"), "70");
    // Names are unique across the steps: one value per declared parameter.
    EXPECT_EQ(values.size(), cam::planParameterInfos().size());
}

TEST(Plan, RunsTheStepsAndCoversTheSurface)
{
    core::NullProgress progress;
    const cam::Plan plan = cam::runPlan(smallFigurine(), fastParams(), progress);
    const auto& m = plan.prepared.filtered;
    EXPECT_NEAR(plan.prepared.model.bounds().size().maxCoeff(), 60.0, 1e-9);  // before the filter
    EXPECT_NEAR(plan.axis.axis.norm(), 1.0, 1e-12);
    // A figurine standing on its base turns best about its height (Z), the long direction.
    EXPECT_GT(std::abs(plan.axis.axis.z()), 0.9) << plan.axis.axis.transpose();
    EXPECT_TRUE(plan.fit.fits);
    EXPECT_NEAR(plan.topArea + plan.bottomArea + plan.sideArea, m.surfaceArea(), 1e-6 * m.surfaceArea());
    EXPECT_EQ(plan.visibility.directionCount(), 24u + 2u);
    EXPECT_EQ(plan.saliency.face.size(), m.faceCount());
    // Every face is in exactly one chart, and the chart lists agree with the per-face labels.
    const auto& seg = plan.segmentation;
    ASSERT_EQ(seg.faceChart.size(), m.faceCount());
    std::vector<int> seen(m.faceCount(), 0);
    for (const auto& c : seg.charts)
        for (auto f : c.faces) {
            ++seen[f];
            EXPECT_EQ(seg.faceChart[f], c.id);
        }
    EXPECT_EQ(std::count(seen.begin(), seen.end(), 1), static_cast<long>(m.faceCount()));
    EXPECT_GE(seg.charts.size(), 3u);  // top, bottom and at least one side chart
    const core::Mesh segMesh = cam::segmentationMesh(plan);
    segMesh.validate("segmentation");
    EXPECT_EQ(segMesh.faceAttr.label.size(), m.faceCount());
    EXPECT_NE(cam::chartColor(0), cam::chartColor(1));
    // Boundary smoothing (A.3.3, Fig. A.8) refined both models the same way, and every
    // per-face result follows the refined faces.
    const auto& bs = plan.boundary;
    ASSERT_EQ(bs.refinement.faceCount(), m.faceCount());
    EXPECT_GE(m.faceCount(), bs.refinement.sourceFaces);
    EXPECT_EQ(plan.prepared.model.faceIndices, m.faceIndices);
    EXPECT_EQ(plan.visibility.faces, m.faceCount());
    EXPECT_LE(bs.lengthAfter, bs.lengthBefore);
    for (std::size_t f = 0; f < m.faceCount(); ++f) {
        const int dir = seg.faceDirection[f];
        EXPECT_EQ(dir, seg.charts[static_cast<std::size_t>(seg.faceChart[f])].direction);
    }
    // Detail recovery (A.3.4) ran on the filtered model: the same faces, closer to the input
    // than the filtered model, within the seed's fidelity (< 1e-2 of the diagonal on average).
    const auto& rec = plan.recovery;
    ASSERT_EQ(rec.restored.vertexCount(), m.vertexCount());
    EXPECT_EQ(rec.restored.faceIndices, m.faceIndices);
    EXPECT_GT(rec.filteredMeanDistance, 0);
    EXPECT_LT(rec.meanDistance, rec.filteredMeanDistance);
    EXPECT_LT(rec.meanDistance, 1e-2);
    EXPECT_GE(rec.sweeps, 1);
}

TEST(Plan, JsonIsDeterministicAndRecordsTheInputs)
{
    core::NullProgress progress;
    const cam::PlanSource src{"figurine.stl", "abc"};
    const auto p = fastParams();
    const std::string a = cam::planJson(cam::runPlan(smallFigurine(), p, progress), p, src);
    const std::string b = cam::planJson(cam::runPlan(smallFigurine(), p, progress), p, src);
    EXPECT_EQ(a, b);
    EXPECT_NE(a.find("\"sha256\": \"abc\""), std::string::npos);
    EXPECT_NE(a.find("\"axis-candidates\": \"200\""), std::string::npos);
    EXPECT_EQ(a.find("_s\""), std::string::npos) << "timings must not be in plan.json";
    EXPECT_NE(a.find("\"boundary_length_after_mm\""), std::string::npos);
    auto noSmoothing = p;
    noSmoothing.boundary.enabled = false;
    const std::string c = cam::planJson(cam::runPlan(smallFigurine(), noSmoothing, progress), noSmoothing, src);
    EXPECT_NE(c.find("\"boundary_smoothing\": null"), std::string::npos);
}

TEST(Plan, UserAxisOverridesAndMustFit)
{
    core::NullProgress progress;
    auto p = fastParams();
    p.userAxis = core::Vec3(0, 0, 1);
    const cam::Plan plan = cam::runPlan(smallFigurine(), p, progress);
    EXPECT_EQ(plan.axis.axis, core::Vec3(0, 0, 1));
    // Across the figurine (X) its 60 mm height must fit the stock's diameter: Ø40 cannot.
    p.userAxis = core::Vec3(1, 0, 0);
    p.prepare.stockDiameter = 40;
    try {
        (void)cam::runPlan(smallFigurine(), p, progress);
        FAIL() << "expected the stock-fit error";
    } catch (const core::InputError& e) {
        EXPECT_NE(std::string(e.what()).find("does not fit the stock"), std::string::npos) << e.what();
    }
}

TEST(Plan, CancelStopsIt)
{
    class CancelLater : public core::Progress {
        int calls = 0;

    protected:
        void onReport(double, std::string_view) override
        {
            if (++calls == 30) requestCancel();
        }
    } progress;
    EXPECT_THROW((void)cam::runPlan(smallFigurine(), fastParams(), progress), core::Cancelled);
}

TEST(Hull, KeepsTheExtremePoints)
{
    const core::Mesh fig = smallFigurine();
    const core::Mesh hull = cam::convexHull(fig);
    EXPECT_LT(hull.vertexCount(), fig.vertexCount());
    EXPECT_EQ(hull.bounds().min, fig.bounds().min);
    EXPECT_EQ(hull.bounds().max, fig.bounds().max);
    for (const core::Vec3& d : {core::Vec3(1, 0, 0), core::Vec3(0.3, 0.4, 0.866), core::Vec3(0, 1, 1).normalized()}) {
        const auto a = cam::fitOnAxis(fig, d, {});
        const auto b = cam::fitOnAxis(hull, d, {});
        EXPECT_NEAR(a.diameterNeeded, b.diameterNeeded, 1e-9);
        EXPECT_NEAR(a.lengthNeeded, b.lengthNeeded, 1e-9);
    }
}

TEST(Plan, SharedKittenWithThePapersSetup)
{
    FRESA_REQUIRE_SHARED_MESHES(dir);
    cam::PlanParams p;
    p.prepare.modelHeight = 70;
    p.prepare.stockDiameter = 72;
    p.prepare.stockLength = 88;
    core::NullProgress progress;
    const cam::Plan plan = cam::runPlan(core::readMesh(dir / "kitten.obj"), p, progress);
    EXPECT_TRUE(plan.fit.fits);
    EXPECT_LE(plan.fit.diameterNeeded, 72.0);
    EXPECT_LE(plan.fit.lengthNeeded, 88.0);
    EXPECT_GT(plan.axis.evaluated, 0u);
    // Most of a scanned figurine is reachable from some direction.
    EXPECT_LT(plan.neverVisibleArea, 0.05 * plan.prepared.filtered.surfaceArea());
    // The paper's kitten has 7 charts; a sane plan has a handful, not dozens.
    EXPECT_GE(plan.segmentation.charts.size(), 3u);
    EXPECT_LE(plan.segmentation.charts.size(), 20u);
}

} // namespace
