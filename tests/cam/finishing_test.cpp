// Tests of the raster finishing's top-down bands: a short-fluted ball follows a steep wall
// without its shank meeting the material (issue #5, real leftover on the kitten's walls).
// SPDX-License-Identifier: GPL-3.0-or-later
#include "fresa/cam/finishing.hpp"

#include "fresa/core/error.hpp"
#include "fresa/core/progress.hpp"
#include "test_shapes.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

using namespace fresa;
using namespace fresa::cam;

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kWallDeg = 65;     // steeper than the ~50 deg a single raster could follow
constexpr double kAllowance = 0.6;  // mm of material left on the hill by the "roughing"

/// A frustum hill: a plateau 12 mm high, a wall at kWallDeg from the horizontal from r = 2.4
/// out to r = 8, then the flat base (z = 0), mm.
double hill(double x, double y)
{
    const double r = std::hypot(x, y);
    return std::clamp((8.0 - r) * std::tan(kWallDeg * std::numbers::pi / 180), 0.0, 12.0);
}

core::Mesh hillMesh()
{
    core::Mesh m;
    const double h = 0.1, lo = -14;
    const int n = 281;
    for (int j = 0; j < n; ++j)
        for (int i = 0; i < n; ++i) m.addVertex(core::Vec3(lo + i * h, lo + j * h, hill(lo + i * h, lo + j * h)));
    for (int j = 0; j + 1 < n; ++j)
        for (int i = 0; i + 1 < n; ++i) {
            const auto v = static_cast<core::Index>(j * n + i);
            m.addTriangle(v, v + 1, v + n + 1);
            m.addTriangle(v, v + n + 1, v + n);
        }
    return m;
}

HeightGrid grid(double cell, double (*f)(double, double))
{
    HeightGrid g;
    g.cell = cell;
    g.x0 = g.y0 = -12;
    g.nx = g.ny = static_cast<int>(std::lround(24 / cell)) + 1;
    g.z.resize(static_cast<std::size_t>(g.nx) * g.ny);
    for (int j = 0; j < g.ny; ++j)
        for (int i = 0; i < g.nx; ++i) g.z[static_cast<std::size_t>(j) * g.nx + i] = f(g.x0 + i * cell, g.y0 + j * cell);
    return g;
}

double stockTop(double x, double y) { return hill(x, y) + kAllowance; }

struct HillCase {
    DropCutter target{hillMesh()};
    FinishingInput input;
    FinishingParams params;
    HillCase()
    {
        input.target = &target;
        input.cutter = ballCutter(1.0);
        // The shank (3 mm from 3 mm above the tip) kept off the target with a margin.
        input.above = {{flatCutter(3.1), 3.0}};
        input.region.x0 = input.region.y0 = -12;
        input.region.cell = 0.25;
        input.region.nx = input.region.ny = 97;
        input.region.on.assign(97u * 97u, 0);
        for (int j = 0; j < 97; ++j)
            for (int i = 0; i < 97; ++i)
                input.region.on[static_cast<std::size_t>(j) * 97 + i] = std::hypot(-12 + i * 0.25, -12 + j * 0.25) <= 10.0;
        input.stockTop = grid(0.25, stockTop);
        input.clearanceZ = 30;
        input.floorZ = -1;
        params.rasterAngleDeg = 0;
    }
};

/// Material on a fine grid, cut by replaying the path; counts the positions where the
/// shank (diameter 3, from 3 mm above the tip; the real part, no margin) is in material
/// more than `slack` mm deep before the cutter takes its own cut there.
struct Replay {
    HeightGrid m = grid(0.1, stockTop);
    std::size_t shankHits = 0;
    double worst = 0;

    double& at(int i, int j) { return m.z[static_cast<std::size_t>(j) * m.nx + i]; }
    void step(const core::Vec3& p, double slack)
    {
        const int ci = static_cast<int>(std::lround((p.x() - m.x0) / m.cell));
        const int cj = static_cast<int>(std::lround((p.y() - m.y0) / m.cell));
        double deepest = 0;
        for (int j = cj - 15; j <= cj + 15; ++j)
            for (int i = ci - 15; i <= ci + 15; ++i) {
                if (i < 0 || j < 0 || i >= m.nx || j >= m.ny) continue;
                const double d = std::hypot(m.x0 + i * m.cell - p.x(), m.y0 + j * m.cell - p.y());
                if (d <= 1.5) deepest = std::max(deepest, at(i, j) - (p.z() + 3.0));
            }
        if (deepest > slack) ++shankHits;
        worst = std::max(worst, deepest);
        for (int j = cj - 5; j <= cj + 5; ++j)
            for (int i = ci - 5; i <= ci + 5; ++i) {
                if (i < 0 || j < 0 || i >= m.nx || j >= m.ny) continue;
                const double d = std::hypot(m.x0 + i * m.cell - p.x(), m.y0 + j * m.cell - p.y());
                if (d <= 0.5) at(i, j) = std::min(at(i, j), p.z() + 0.5 - std::sqrt(0.25 - d * d));
            }
    }
    void run(const Toolpath& path, double slack)
    {
        for (std::size_t k = 1; k < path.moves.size(); ++k) {
            const core::Vec3& a = path.moves[k - 1].to;
            const core::Vec3& b = path.moves[k].to;
            const int n = std::max(1, static_cast<int>(std::ceil((b - a).norm() / 0.05)));
            for (int s = 1; s <= n; ++s) step(a + (b - a) * (double(s) / n), slack);
        }
    }
};

/// Share of the wall's cells (3 < r < 7.5) where some cut point in the cell or a neighbour
/// comes within 0.01 mm of the tool's contact with the target: on the two flanks the passes
/// (along X) run down, within 27 deg of the slope. Where they follow the wall's contour they
/// are 0.28 / cos 65 = 0.66 mm apart on it, and leave scallops 0.13 mm high that the shank's
/// margin keeps clear of: a raster's limit, not the bands'.
double wallReached(const HillCase& s, const Toolpath& path)
{
    const HeightGrid& g = s.input.stockTop;
    std::vector<double> lowest(g.z.size(), kInf);
    // Along every cut move (merged chords run long where the passes follow a contour).
    for (std::size_t k = 1; k < path.moves.size(); ++k) {
        if (path.moves[k].kind != MoveKind::Cut) continue;
        const core::Vec3& a = path.moves[k - 1].to;
        const core::Vec3& b = path.moves[k].to;
        const int n = std::max(1, static_cast<int>(std::ceil((b - a).head<2>().norm() / 0.05)));
        for (int t = 0; t <= n; ++t) {
            const core::Vec3 p = a + (b - a) * (double(t) / n);
            const int i = static_cast<int>(std::lround((p.x() - g.x0) / g.cell));
            const int j = static_cast<int>(std::lround((p.y() - g.y0) / g.cell));
            if (i < 0 || j < 0 || i >= g.nx || j >= g.ny) continue;
            double& l = lowest[static_cast<std::size_t>(j) * g.nx + i];
            l = std::min(l, p.z() - dropTool(s.input, p.x(), p.y()));
        }
    }
    std::size_t wall = 0, reached = 0;
    for (int j = 0; j < g.ny; ++j)
        for (int i = 0; i < g.nx; ++i) {
            const double x = g.x0 + i * g.cell, y = g.y0 + j * g.cell, r = std::hypot(x, y);
            if (r <= 3.0 || r >= 7.5 || std::abs(y) > 0.5 * std::abs(x)) continue;
            ++wall;
            // The passes are a stepover apart, a little more than a cell: a neighbour's.
            double best = kInf;
            for (int dj = -1; dj <= 1; ++dj)
                for (int di = -1; di <= 1; ++di) best = std::min(best, lowest[static_cast<std::size_t>(j + dj) * g.nx + i + di]);
            if (best <= 0.01) ++reached;
        }
    return double(reached) / double(wall);
}

} // namespace

TEST(FinishingBands, ShortFlutedBallFollowsASteepWallWithoutTheShankInMaterial)
{
    HillCase s;
    core::NullProgress progress;
    // The shank's clearance as the job gives it: widened and lowered by a 0.25 mm cell.
    const std::vector<std::pair<double, double>> parts = {{3.5, 2.75}};

    // One raster with the clearance against the material before the operation: the shank
    // meets the allowance up the wall, so the tip stays high on it.
    FinishingInput once = s.input;
    once.minTip = toolClearanceFloor(s.input.stockTop, parts);
    const FinishingResult a = runFinishing(once, s.params, progress);
    EXPECT_EQ(a.bands, 1);
    const double onceReached = wallReached(s, a.path);
    EXPECT_LT(onceReached, 0.2);

    // Top-down bands: the wall is finished down to the base.
    FinishingInput banded = s.input;
    banded.clearanceStock = s.input.stockTop;
    banded.clearanceParts = parts;
    const FinishingResult b = runFinishing(banded, s.params, progress);
    EXPECT_GT(b.bands, 3);  // 12.6 mm of tips, bands of 2.25 mm
    EXPECT_GT(wallReached(s, b.path), 0.97);

    // Never below the target, and the shank never in material (replayed on a 0.1 mm grid,
    // with the real 3 mm shank): at most the scallop's few hundredths.
    for (const auto& mv : b.path.moves)
        if (mv.kind == MoveKind::Cut) { ASSERT_GE(mv.to.z(), dropTool(s.input, mv.to.x(), mv.to.y()) - 1e-6); }
    Replay replay;
    replay.run(b.path, 0.03);
    EXPECT_EQ(replay.shankHits, 0u) << "deepest " << replay.worst << " mm";
    EXPECT_LT(replay.worst, 0.03);

    // The same replay of a single raster without any shank clearance shows the collisions
    // the bands avoid (the check can fail).
    const FinishingResult c = runFinishing(s.input, s.params, progress);
    Replay blind;
    blind.run(c.path, 0.03);
    EXPECT_GT(blind.shankHits, 100u);

    // Nothing is milled twice: the banded raster cuts about as long as the single one.
    EXPECT_LT(b.cutLength, 1.3 * c.cutLength);
}

TEST(FinishingBands, WithoutClearancePartsTheRasterIsOneBand)
{
    HillCase s;
    core::NullProgress progress;
    const FinishingResult a = runFinishing(s.input, s.params, progress);
    FinishingInput withStockOnly = s.input;
    withStockOnly.clearanceStock = s.input.stockTop;  // no parts: no bands
    const FinishingResult b = runFinishing(withStockOnly, s.params, progress);
    EXPECT_EQ(a.bands, 1);
    EXPECT_EQ(b.bands, 1);
    ASSERT_EQ(a.path.moves.size(), b.path.moves.size());
    for (std::size_t i = 0; i < a.path.moves.size(); ++i) EXPECT_EQ(a.path.moves[i].to, b.path.moves[i].to);
}

TEST(FinishingBands, MalformedClearanceInputIsRefused)
{
    HillCase s;
    core::NullProgress progress;
    FinishingInput bad = s.input;
    bad.clearanceStock = s.input.stockTop;
    bad.clearanceStock.z.pop_back();
    bad.clearanceParts = {{3.5, 2.75}};
    EXPECT_THROW(runFinishing(bad, s.params, progress), core::InputError);
    FinishingInput badPart = s.input;
    badPart.clearanceStock = s.input.stockTop;
    badPart.clearanceParts = {{-1.0, 2.75}};
    EXPECT_THROW(runFinishing(badPart, s.params, progress), core::UsageError);
}

// A tool whose holder clears a tall block only beyond a given distance has a cliff in its
// height: 7 mm up within a hair. A chord from the top of the cliff down to the next sample
// leaves the top before the midpoint, and the holder would cut the block's corner there.
// Every point of every cut must stay at or above the tool's height (fresa verify of the
// kitten found the shank grazing the stock where the holder clears the kept slab).
TEST(FinishingChords, NoCutPassesBelowTheToolsHeightAtACliff)
{
    core::Mesh m = test::boxMesh({-20, -20, -1}, {20, 20, 0});  // the floor
    const core::Mesh block = test::boxMesh({-2, -2, 0}, {2, 2, 12});
    const auto base = static_cast<core::Index>(m.vertexCount());
    for (const auto& v : block.vertices) m.addVertex(v);
    for (std::size_t f = 0; f < block.faceCount(); ++f) {
        const auto idx = block.face(f);
        m.addTriangle(base + idx[0], base + idx[1], base + idx[2]);
    }
    const DropCutter target(m);
    FinishingInput in;
    in.target = &target;
    in.cutter = ballCutter(1.0);
    in.above = {{flatCutter(6.0), 5.0}};  // a 6 mm "holder" from 5 mm above the tip
    in.region.x0 = in.region.y0 = -9;
    in.region.cell = 0.25;
    in.region.nx = in.region.ny = 73;
    in.region.on.assign(73u * 73u, 0);
    for (int j = 0; j < 73; ++j)
        for (int i = 0; i < 73; ++i) {
            const double x = -9 + i * 0.25, y = -9 + j * 0.25;
            // A ring around the block: the holder meets the block on its inner part.
            in.region.on[static_cast<std::size_t>(j) * 73 + i] = std::max(std::abs(x), std::abs(y)) >= 2.75;
        }
    in.clearanceZ = 30;
    in.floorZ = -1;
    core::NullProgress progress;
    std::size_t checked = 0, below = 0;
    double worst = 0;
    // Raster angles that cross the cliff (3 mm from the block) at many phases.
    for (const double angle : {0.0, 17.0, 33.0}) {
        FinishingParams params;
        params.rasterAngleDeg = angle;
        const FinishingResult r = runFinishing(in, params, progress);
        ASSERT_GT(r.passes, 10);
        for (std::size_t k = 1; k < r.path.moves.size(); ++k) {
            if (r.path.moves[k].kind != MoveKind::Cut) continue;
            const core::Vec3& a = r.path.moves[k - 1].to;
            const core::Vec3& b = r.path.moves[k].to;
            const int n = std::max(1, static_cast<int>(std::ceil((b - a).head<2>().norm() / 0.005)));
            for (int t = 1; t < n; ++t) {
                const core::Vec3 p = a + (b - a) * (double(t) / n);
                const double deficit = dropTool(in, p.x(), p.y()) - p.z();
                ++checked;
                worst = std::max(worst, deficit);
                // The chord merge may lift or lower a move by its tolerance (0.002 mm).
                if (deficit > params.tolerance + 1e-3) ++below;
            }
        }
    }
    EXPECT_GT(checked, 10000u);
    EXPECT_EQ(below, 0u) << "deepest " << worst << " mm below the tool's height";
}
