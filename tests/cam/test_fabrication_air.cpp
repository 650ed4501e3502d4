// Tests of the fabrication sequence's air clearing where the rotation axis runs through air.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// Regression of issue 3 (kitten: side-a087, 3holes: side-a186 failed with "stock ∩
// embedded shape is not a closed manifold"): every side setup's floor lay on a plane
// through the rotation axis, so where the axis crosses air, the floors of several setups
// cut the material down to the axis line (or two opposite setups left a sheet of no
// thickness) and the exact intersection was not a 2-manifold.
#include "fresa/cam/fabrication.hpp"

#include "fresa/core/check.hpp"

#include "mesh_expectations.hpp"
#include "test_shapes.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

namespace fresa::cam {
namespace {

using core::Vec3;

void expectClosed(const core::Mesh& m, const std::string& what) { test::expectClosedOutward(m, what); }

/// Two 20 x 20 mm blocks on the rotation axis (+X), x in [-20, -6] and [6, 20]: in the
/// 12 mm gap between them every column of every side setup misses the model, and the axis
/// runs through that air. Charts: bottom (-X cap), top (+X cap), one side chart per
/// direction -Y, +Y, -Z, +Z (both blocks' faces); the two inner caps go to the +Z chart.
JobPlan twoBlocksPlan()
{
    JobPlan p;
    p.charts.push_back({0, JobPlan::ChartInfo::Kind::Bottom, Vec3(1, 0, 0), 0});
    p.charts.push_back({1, JobPlan::ChartInfo::Kind::Top, Vec3(-1, 0, 0), 0});
    p.charts.push_back({2, JobPlan::ChartInfo::Kind::Side, Vec3(0, 1, 0), 0});   // -Y faces
    p.charts.push_back({3, JobPlan::ChartInfo::Kind::Side, Vec3(0, -1, 0), 0});  // +Y faces
    p.charts.push_back({4, JobPlan::ChartInfo::Kind::Side, Vec3(0, 0, 1), 0});   // -Z faces
    p.charts.push_back({5, JobPlan::ChartInfo::Kind::Side, Vec3(0, 0, -1), 0});  // +Z faces
    for (int b = 0; b < 2; ++b) {
        const double x0 = b == 0 ? -20 : 6, x1 = b == 0 ? -6 : 20;
        const core::Mesh box = test::boxMesh({x0, -10, -10}, {x1, 10, 10});
        const auto base = static_cast<core::Index>(p.model.vertexCount());
        for (const auto& v : box.vertices) p.model.addVertex(v);
        for (std::size_t f = 0; f < box.faceCount(); ++f) {
            std::vector<core::Index> idx;
            for (auto i : box.face(f)) idx.push_back(base + i);
            p.model.addFace(idx);
        }
        // boxMesh's face order: -X, +X, -Y, +Y, -Z, +Z.
        p.faceChart.insert(p.faceChart.end(), {b == 0 ? 0 : 5, b == 0 ? 5 : 1, 2, 3, 4, 5});
    }
    p.axis = Vec3::UnitX();
    p.stock = Stock{40, 60};
    return p;
}

TEST(FabricationAir, AxisThroughAirIsClearedAndEveryMeshIsClosed)
{
    const JobPlan plan = twoBlocksPlan();
    FabricationParams params;
    params.resolution = 1.0;
    core::NullProgress progress;
    Fabrication fab;
    ASSERT_NO_THROW(fab = runFabrication(plan, params, progress));
    ASSERT_EQ(fab.setups.size(), 6u);  // four sides, two ends
    for (const auto& s : fab.setups) {
        expectClosed(s.stock, s.name + " stock");
        expectClosed(s.target, s.name + " target");
        EXPECT_LE(s.targetVolume, s.stockVolume + 1e-6) << s.name;
    }
    // After the four sides, the middle of the gap (stock x = 30, beyond protectMargin plus
    // the grid's dilation from both blocks) holds no material, on the axis or off it; the
    // blocks stay. A side frame keeps the stock's x and the axis at Y = Z = 0.
    const FabricationSetup& lastSide = fab.setups[3];
    ASSERT_EQ(lastSide.kind, FabricationSetup::Kind::Side);
    const core::Mesh& t = lastSide.target;
    for (double r : {0.0, 0.3, 2.0, 6.0, 12.0})
        for (int k = 0; k < 8; ++k) {
            const double a = 2 * std::numbers::pi * (k + 0.25) / 8;
            const Vec3 p(30.0, r * std::cos(a), r * std::sin(a));
            EXPECT_FALSE(test::insideByRayParity(t, p)) << "material left in the gap at r = " << r << ", k = " << k;
        }
    for (double x : {12.0, 18.0, 42.0, 48.0})
        for (const Vec3& q : {Vec3(x, 0, 0), Vec3(x, 6, -6), Vec3(x, -5, 4)}) {  // stock frame, radius < 10
            const Vec3 p = lastSide.rotation * q + lastSide.offset;
            EXPECT_TRUE(test::insideByRayParity(t, p)) << "a block point is missing at " << q.transpose();
        }
}

} // namespace
} // namespace fresa::cam
