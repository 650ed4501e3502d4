// Tests of the fabrication sequence (seed A.3.5): embedding walls, chart order, exact boolean chain.
// SPDX-License-Identifier: GPL-3.0-or-later
#include "fresa/cam/fabrication.hpp"

#include "fresa/core/check.hpp"
#include "fresa/core/error.hpp"

#include "mesh_expectations.hpp"
#include "test_shapes.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <numbers>

namespace fresa::cam {
namespace {

using core::Vec3;

bool inside(const core::Mesh& m, const Vec3& p) { return test::insideByRayParity(m, p); }

double volumeOf(const core::Mesh& m)
{
    const auto r = core::checkMesh(m, core::CheckParams{false, 1e-14, 10});
    return r.volume.value_or(-1);
}

void expectClosed(const core::Mesh& m, const std::string& what) { test::expectClosedOutward(m, what); }

/// A prism along X (the rotation axis) over a convex polygon `section` (y, z, counter-
/// clockwise), x in [-hx, hx]: one side chart per side face, a bottom (-X) and a top (+X).
JobPlan prismPlan(const std::vector<Eigen::Vector2d>& section, double hx, Stock stock)
{
    JobPlan p;
    const auto n = static_cast<core::Index>(section.size());
    for (const auto& s : section) p.model.addVertex({-hx, s.x(), s.y()});
    for (const auto& s : section) p.model.addVertex({hx, s.x(), s.y()});
    std::vector<core::Index> cap;
    for (core::Index k = n; k-- > 0;) cap.push_back(k);  // -X cap
    p.model.addFace(cap);
    cap.clear();
    for (core::Index k = 0; k < n; ++k) cap.push_back(n + k);  // +X cap
    p.model.addFace(cap);
    p.charts.push_back({0, JobPlan::ChartInfo::Kind::Bottom, Vec3(1, 0, 0), 0});
    p.charts.push_back({1, JobPlan::ChartInfo::Kind::Top, Vec3(-1, 0, 0), 0});
    p.faceChart = {0, 1};
    for (core::Index k = 0; k < n; ++k) {
        const core::Index l = (k + 1) % n;
        p.model.addQuad(k, l, n + l, n + k);
        const Eigen::Vector2d e = section[l] - section[k];
        const Vec3 normal = Vec3(0, e.y(), -e.x()).normalized();
        p.charts.push_back({static_cast<int>(k) + 2, JobPlan::ChartInfo::Kind::Side, -normal, 0});
        p.faceChart.push_back(static_cast<int>(k) + 2);
    }
    p.axis = Vec3::UnitX();
    p.stock = stock;
    return p;
}

JobPlan boxPlan() { return prismPlan({{-10, -10}, {10, -10}, {10, 10}, {-10, 10}}, 20, Stock{40, 60}); }

std::vector<Eigen::Vector2d> octagon(double apothem)
{
    std::vector<Eigen::Vector2d> s;
    const double r = apothem / std::cos(std::numbers::pi / 8);
    for (int k = 0; k < 8; ++k) {
        const double t = std::numbers::pi / 8 + k * std::numbers::pi / 4 - std::numbers::pi / 2;
        s.emplace_back(r * std::cos(t), r * std::sin(t));
    }
    return s;
}

/// The box's four side setups, on staggered grids (the default) or on one grid: the box's
/// faces lie on grid planes, and the shapes' creases cross them at shallow angles; the
/// rounded stock of each setup must keep the exact volume (1e-6): the repair of the float
/// rounding may not move material.
void checkBoxTargets(double stagger)
{
    SCOPED_TRACE("gridStagger " + std::to_string(stagger));
    const JobPlan plan = boxPlan();
    FabricationParams params;
    params.endSetups = false;
    params.resolution = 1.0;
    params.gridStagger = stagger;
    core::NullProgress progress;
    const Fabrication fab = runFabrication(plan, params, progress);
    ASSERT_EQ(fab.setups.size(), 4u);
    double previous = std::numbers::pi * 20 * 20 * 60 * 1.0001;
    for (std::size_t k = 0; k < fab.setups.size(); ++k) {
        const auto& s = fab.setups[k];
        expectClosed(s.stock, s.name + " stock");
        expectClosed(s.target, s.name + " target");
        EXPECT_EQ(s.charts.size(), 1u);
        EXPECT_LE(s.targetVolume, s.stockVolume + 1e-6);
        EXPECT_GT(s.removedVolume, 100.0) << s.name;
        EXPECT_LE(s.stockVolume, previous + 1e-6);
        EXPECT_NEAR(s.stockVolume, volumeOf(s.stock), 1e-6 * s.stockVolume);
        if (k > 0) {
            EXPECT_NEAR(s.stockVolume, fab.setups[k - 1].targetVolume, 1e-6 * s.stockVolume);
        }
        previous = s.targetVolume;
        // target_k ⊆ stock_k, sampled on a grid (same frame).
        int tested = 0;
        for (double x = 1; x < 60; x += 7.3)
            for (double y = -19; y < 19; y += 3.1)
                for (double z = -19; z < 19; z += 3.3)
                    if (inside(s.target, {x, y, z})) {
                        ++tested;
                        EXPECT_TRUE(inside(s.stock, {x, y, z})) << s.name << " at " << x << " " << y << " " << z;
                    } else {
                        continue;
                    }
        EXPECT_GT(tested, 50);
    }
    EXPECT_EQ(fab.wrongDirectionArea, 0.0);
    // The last target is the box (stock frame: x in [10, 50], |y|, |z| <= 10) within the grid
    // tolerance, plus the clamped stock beyond the box's ends.
    const auto& last = fab.setups.back();
    auto toSetup = [&](const Vec3& ps) { return Vec3(last.rotation * ps + last.offset); };
    const double tol = 2 * params.resolution + 0.05;
    for (double x = 12; x < 49; x += 4.1)
        for (double y = -14; y <= 14; y += 0.93)
            for (double z = -14; z <= 14; z += 0.97) {
                const bool inBox = std::abs(y) < 9.99 && std::abs(z) < 9.99;
                const bool outBox = std::abs(y) > 10 + tol || std::abs(z) > 10 + tol;
                if (inBox) {
                    EXPECT_TRUE(inside(last.target, toSetup({x, y, z}))) << x << " " << y << " " << z;
                }
                if (outBox) {
                    EXPECT_FALSE(inside(last.target, toSetup({x, y, z}))) << x << " " << y << " " << z;
                }
            }
    const double expected = 40.0 * 20 * 20 + std::numbers::pi * 20 * 20 * 20;
    // The clamped slabs lose at most a cell-wide wedge where they meet the box's ends.
    EXPECT_GT(last.targetVolume, expected - 2 * std::numbers::pi * 400 * params.resolution);
    EXPECT_LT(last.targetVolume, expected + 80 * 40 * tol + 2 * std::numbers::pi * 400 * params.resolution);
}

TEST(Fabrication, BoxTargetsConvergeToTheBox)
{
    EXPECT_EQ(FabricationParams{}.gridStagger, 1.0);
    checkBoxTargets(1.0);
    checkBoxTargets(0.0);
}

TEST(Fabrication, WallsTiltThenStep)
{
    // An octagonal prism: from each side direction the two neighbouring faces are seen at
    // 45 deg. Without air clearing, the first setup keeps everything below its chart's
    // walls: 25 deg tilted for 3 mm beyond the boundary, then 1.5 mm treads with 2 mm risers.
    const JobPlan plan = prismPlan(octagon(8), 8, Stock{44, 30});
    FabricationParams params;
    params.clearAir = false;
    params.stepWidth = 1.5;
    params.stepHeight = 2;
    params.resolution = 0.5;
    params.endSetups = false;
    core::NullProgress progress;
    const Fabrication fab = runFabrication(plan, params, progress);
    ASSERT_EQ(fab.setups.size(), 8u);
    EXPECT_EQ(fab.wrongDirectionArea, 0.0) << "the walls must keep the later charts untouched";
    EXPECT_EQ(fab.orderCost, 0.0);
    const auto& s = fab.setups.front();
    const double half = 8 * std::tan(std::numbers::pi / 8);  // chart half width
    const double cot = 1 / std::tan(25 * std::numbers::pi / 180);
    struct Probe {
        double r, h, tol;
    };
    const Probe probes[] = {
        {1.5, 8 + 1.5 * cot, 1.2},         // tilted band (grid: +-1 cell of distance)
        {3.75, 8 + 3 * cot + 2, 0.6},      // first step
        {5.25, 8 + 3 * cot + 4, 0.6},      // second step
    };
    const double R = 22;
    for (double side : {-1.0, 1.0})
        for (const auto& pr : probes) {
            const double y = side * (half + pr.r);
            ASSERT_LT(std::hypot(y, pr.h + pr.tol), R);
            EXPECT_TRUE(inside(s.shape, {15, y, pr.h - pr.tol})) << "r " << pr.r;
            EXPECT_FALSE(inside(s.shape, {15, y, pr.h + pr.tol})) << "r " << pr.r;
            EXPECT_TRUE(inside(s.target, {15, y, pr.h - pr.tol})) << "r " << pr.r;
            EXPECT_FALSE(inside(s.target, {15, y, pr.h + pr.tol})) << "r " << pr.r;
        }
    // Over the chart itself the shape is the chart's plane.
    EXPECT_TRUE(inside(s.target, {15, 0, 7.8}));
    EXPECT_FALSE(inside(s.target, {15, 0, 8.3}));
    for (const auto& st : fab.setups) expectClosed(st.target, st.name + " target");
}

TEST(Fabrication, EndsAndDeterministicFiles)
{
    const JobPlan plan = boxPlan();
    FabricationParams params;
    params.resolution = 1.5;
    core::NullProgress progress;
    const Fabrication a = runFabrication(plan, params, progress);
    const Fabrication b = runFabrication(plan, params, progress);
    ASSERT_EQ(a.setups.size(), 6u);
    EXPECT_EQ(a.setups[4].name, "end-bottom");
    EXPECT_EQ(a.setups[5].name, "end-top");
    for (const auto& s : a.setups) {
        expectClosed(s.target, s.name + " target");
        EXPECT_LE(s.targetVolume, s.stockVolume + 1e-6);
    }
    // After both ends the part is the box within the grid tolerance.
    const auto& last = a.setups.back();
    const double box = 40.0 * 20 * 20;
    EXPECT_GT(last.targetVolume, box * 0.999);
    EXPECT_LT(last.targetVolume, box * 1.45);
    auto toSetup = [&](const Vec3& ps) { return Vec3(last.rotation * ps + last.offset); };
    EXPECT_TRUE(inside(last.target, toSetup({11, 0, 0})));
    EXPECT_FALSE(inside(last.target, toSetup({7, 0, 0})));
    EXPECT_FALSE(inside(last.target, toSetup({53, 0, 0})));

    // The mold for the second end (top): the box stands first end down in a pocket
    // moldDepth = clamp(slab 10 + 2, 3, 15) = 12 mm deep, the box's 20 x 20 section (one node
    // wider), in a block 6 mm beyond the stock and 8 mm below the pocket.
    expectClosed(a.mold, "mold");
    EXPECT_DOUBLE_EQ(a.moldDepth, 12.0);
    EXPECT_FALSE(inside(a.mold, {0, 0, -11}));      // the pocket
    EXPECT_FALSE(inside(a.mold, {9.9, -9.9, -11.9}));  // the box's corner fits
    EXPECT_TRUE(inside(a.mold, {0, 0, -12.5}));     // under the pocket's floor
    EXPECT_TRUE(inside(a.mold, {15, 15, -1}));      // beside the pocket
    EXPECT_FALSE(inside(a.mold, {0, 0, -20.5}));    // below the block
    EXPECT_TRUE(a.mold.vertices == b.mold.vertices && a.mold.faceIndices == b.mold.faceIndices);
    const double block = 52.0 * 52.0 * 20.0;
    EXPECT_GT(volumeOf(a.mold), block - 26.0 * 26.0 * 12.0);
    EXPECT_LT(volumeOf(a.mold), block - 20.0 * 20.0 * 12.0);

    const auto dir = std::filesystem::temp_directory_path() / "fresa_fab_test";
    std::filesystem::remove_all(dir);
    const FabricationFiles fa = writeFabrication(a, dir / "a");
    const FabricationFiles fb = writeFabrication(b, dir / "b");
    ASSERT_EQ(fa.setups.size(), 6u);
    EXPECT_EQ(fa.setups[0].stock, "setups/01-" + a.setups[0].name + "/stock.stl");
    EXPECT_EQ(fabricationSetupsJson(a, fa), fabricationSetupsJson(b, fb));
    EXPECT_EQ(fa.mold, "mold.stl");
    EXPECT_TRUE(std::filesystem::is_regular_file(dir / "a" / "mold.stl"));
    auto bytes = [](const std::filesystem::path& p) {
        std::ifstream in(p, std::ios::binary);
        return std::string(std::istreambuf_iterator<char>(in), {});
    };
    // Two runs give the same meshes (canonical order) and the same STL bytes for every setup.
    for (std::size_t k = 0; k < a.setups.size(); ++k) {
        const auto &sa = a.setups[k], &sb = b.setups[k];
        EXPECT_TRUE(sa.target.vertices == sb.target.vertices) << sa.name;
        EXPECT_TRUE(sa.target.faceIndices == sb.target.faceIndices) << sa.name;
        EXPECT_EQ(sa.targetVolume, sb.targetVolume) << sa.name;
        for (const auto& rel : {fa.setups[k].stock, fa.setups[k].target}) {
            const std::string x = bytes(dir / "a" / rel), y = bytes(dir / "b" / rel);
            EXPECT_GT(x.size(), 84u) << rel;
            EXPECT_TRUE(x == y) << rel << " differs between two runs";
        }
    }
    std::filesystem::remove_all(dir);
}

TEST(Fabrication, BadInput)
{
    core::NullProgress progress;
    FabricationParams params;
    params.resolution = 2.0;
    {
        JobPlan p = boxPlan();
        p.faceChart.pop_back();
        EXPECT_THROW(runFabrication(p, params, progress), core::InputError);
    }
    {
        JobPlan p = boxPlan();
        p.faceChart[3] = 99;
        EXPECT_THROW(runFabrication(p, params, progress), core::InputError);
    }
    {
        JobPlan p = boxPlan();
        for (auto& c : p.charts)
            if (c.kind == JobPlan::ChartInfo::Kind::Side) c.kind = JobPlan::ChartInfo::Kind::Top;
        EXPECT_THROW(runFabrication(p, params, progress), core::InputError);
    }
    {
        JobPlan p = boxPlan();
        p.charts[2].travel = Vec3(1, 0, 0);  // along the axis
        EXPECT_THROW(runFabrication(p, params, progress), core::InputError);
    }
    {
        JobPlan p = boxPlan();
        p.stock.diameter = 20;  // the box's corners stick out
        EXPECT_THROW(runFabrication(p, params, progress), core::InputError);
    }
    {
        FabricationParams bad = params;
        bad.wallAngle = 0;
        EXPECT_THROW(runFabrication(boxPlan(), bad, progress), core::UsageError);
        bad = params;
        bad.resolution = -1;
        EXPECT_THROW(runFabrication(boxPlan(), bad, progress), core::UsageError);
        bad = params;
        bad.gridStagger = 1.5;  // more than one cell
        EXPECT_THROW(runFabrication(boxPlan(), bad, progress), core::UsageError);
    }
    {
        core::NullProgress cancelled;
        cancelled.requestCancel();
        EXPECT_THROW(runFabrication(boxPlan(), params, cancelled), core::Cancelled);
    }
}

// The walls' erosion by a disk (detail::diskMinimum, row windows) against trying every
// node of the disk, and a known answer: one finite node spreads over exactly the lattice
// points of the disk around it.
TEST(FabricationDiskMinimum, MatchesEveryOffsetAndTheLatticeDisk)
{
    const int nx = 37, ny = 23;
    const double cell = 0.5;
    std::vector<double> one(static_cast<std::size_t>(nx) * ny, std::numeric_limits<double>::infinity());
    const int ci = 11, cj = 9;
    one[static_cast<std::size_t>(cj) * nx + ci] = 2.5;
    const double radius = 3.0;  // 6 cells
    const auto spread = detail::diskMinimum(one, nx, ny, cell, radius);
    int covered = 0;
    for (int j = 0; j < ny; ++j)
        for (int i = 0; i < nx; ++i) {
            const bool in = (i - ci) * (i - ci) + (j - cj) * (j - cj) <= 36;
            const double v = spread[static_cast<std::size_t>(j) * nx + i];
            if (in) {
                EXPECT_EQ(v, 2.5) << i << " " << j;
                ++covered;
            } else {
                EXPECT_EQ(v, std::numeric_limits<double>::infinity()) << i << " " << j;
            }
        }
    EXPECT_EQ(covered, 113);  // lattice points with di^2 + dj^2 <= 36
    // Pseudo-random values (with +inf holes, as the free columns have) and radii from none to
    // beyond the grid: the same values bit for bit.
    std::vector<double> values(one.size());
    std::uint32_t state = 12345;
    for (auto& v : values) {
        state = state * 1664525u + 1013904223u;
        v = (state >> 8) % 7 == 0 ? std::numeric_limits<double>::infinity() : double(state >> 8) / 16777216.0 * 40 - 20;
    }
    for (const double r : {0.0, 0.4, 0.5, 1.3, 3.0, 5.0, 8.0, 25.0}) {
        SCOPED_TRACE("radius " + std::to_string(r));
        const auto fast = detail::diskMinimum(values, nx, ny, cell, r);
        const auto direct = detail::diskMinimumDirect(values, nx, ny, cell, r);
        ASSERT_EQ(fast.size(), direct.size());
        std::size_t differ = 0;
        for (std::size_t k = 0; k < fast.size(); ++k) differ += fast[k] != direct[k];
        EXPECT_EQ(differ, 0u);
        if (r == 0.0) {
            for (std::size_t k = 0; k < fast.size(); ++k) EXPECT_EQ(fast[k], values[k]);
        }
    }
    EXPECT_THROW(detail::diskMinimum(values, nx, ny + 1, cell, 1.0), core::UsageError);
    EXPECT_THROW(detail::diskMinimum(values, nx, ny, 0.0, 1.0), core::UsageError);
}

} // namespace
} // namespace fresa::cam
