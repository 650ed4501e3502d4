// Tests of the z-level roughing on synthetic height grids, replayed by a small material simulator.
// SPDX-License-Identifier: GPL-3.0-or-later
#include "fresa/cam/roughing.hpp"

#include "fresa/core/error.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <limits>
#include <numbers>

using fresa::cam::HeightGrid;
using fresa::cam::MoveKind;
using fresa::cam::RoughingInput;
using fresa::cam::RoughingParams;
using fresa::cam::RoughingResult;
using fresa::cam::runRoughing;

namespace {

constexpr double kNoMaterial = -std::numeric_limits<double>::infinity();

HeightGrid grid(int nx, int ny, double cell, const std::function<double(double, double)>& f)
{
    HeightGrid g;
    g.cell = cell;
    g.nx = nx;
    g.ny = ny;
    g.z.resize(std::size_t(nx) * ny);
    for (int j = 0; j < ny; ++j)
        for (int i = 0; i < nx; ++i) g.z[std::size_t(j) * nx + i] = f(i * cell, j * cell);
    return g;
}

bool inBox(double x, double y, double x0, double y0, double x1, double y1)
{
    return x >= x0 - 1e-9 && x <= x1 + 1e-9 && y >= y0 - 1e-9 && y <= y1 + 1e-9;
}

/// A 20 x 16 mm slab, top 5, in a 28 x 24 mm grid of 0.25 mm cells; floor from `floorFn`.
RoughingInput slab(const std::function<double(double, double)>& floorFn)
{
    RoughingInput in;
    in.stockTop = grid(113, 97, 0.25, [](double x, double y) { return inBox(x, y, 4, 4, 24, 20) ? 5.0 : kNoMaterial; });
    in.floor = grid(113, 97, 0.25, floorFn);
    in.toolDiameter = 3.0;
    in.clearanceZ = 15.0;
    in.fluteLength = 12.0;
    return in;
}

struct Replay {
    int gouges = 0;            ///< samples with the tool tip below the floor of its cell
    int outside = 0;           ///< samples with the centre outside the grid
    int rapidsInMaterial = 0;  ///< rapid samples below clearance with material in the footprint
    int plunges = 0;           ///< descending feed moves into material steeper than the ramp
    std::vector<double> top;   ///< simulated material top after the toolpath
};

/// Replays the toolpath on the stock: samples every move at cell/4, checks, then removes
/// the material within R of each feed sample down to the tool tip.
Replay replay(const RoughingInput& in, const RoughingResult& res, double rampDeg)
{
    Replay r;
    const HeightGrid& g = in.stockTop;
    r.top = g.z;
    const double R = 0.5 * in.toolDiameter, c = g.cell;
    const double tanA = std::tan(rampDeg * std::numbers::pi / 180.0);
    const int rc = int(std::ceil(R / c)) + 1;
    const auto& moves = res.path.moves;
    for (std::size_t m = 0; m < moves.size(); ++m) {
        const auto a = m == 0 ? moves[0].to : moves[m - 1].to;
        const auto b = moves[m].to;
        const bool rapid = moves[m].kind == MoveKind::Rapid;
        const double horiz = std::hypot(b.x() - a.x(), b.y() - a.y());
        const double len = (b - a).norm();
        const int steps = std::max(1, int(std::ceil(len / (0.25 * c))));
        bool plunged = false;
        for (int s = 0; s <= steps; ++s) {
            const auto p = a + (b - a) * (double(s) / steps);
            const long ci = std::lround((p.x() - g.x0) / c), cj = std::lround((p.y() - g.y0) / c);
            if (ci < 0 || cj < 0 || ci >= g.nx || cj >= g.ny) {
                ++r.outside;
                continue;
            }
            if (in.floor.z[std::size_t(cj) * g.nx + ci] > p.z() + 1e-9) ++r.gouges;
            bool material = false;
            for (long j = std::max(0L, cj - rc); j <= std::min(long(g.ny) - 1, cj + rc); ++j)
                for (long i = std::max(0L, ci - rc); i <= std::min(long(g.nx) - 1, ci + rc); ++i) {
                    const double dx = g.x0 + i * c - p.x(), dy = g.y0 + j * c - p.y();
                    if (dx * dx + dy * dy > R * R) continue;
                    double& t = r.top[std::size_t(j) * g.nx + i];
                    if (t > p.z() + 1e-5) material = true;
                    if (!rapid) t = std::min(t, p.z());
                }
            if (rapid && material && p.z() < in.clearanceZ - 1e-9) ++r.rapidsInMaterial;
            if (!rapid && material && b.z() < a.z() - 1e-12 && !plunged) {
                if (horiz == 0 || (a.z() - b.z()) / horiz > tanA + 1e-6) {
                    ++r.plunges;
                    plunged = true;
                }
            }
        }
    }
    return r;
}

/// Length of the Cut moves near a point (midpoint within [rMin, rMax]) turning clockwise
/// and counter-clockwise about it, at height z.
std::pair<double, double> turning(const RoughingResult& res, double cx, double cy, double rMin, double rMax, double z)
{
    double cw = 0, ccw = 0;
    const auto& mv = res.path.moves;
    for (std::size_t m = 1; m < mv.size(); ++m) {
        if (mv[m].kind != MoveKind::Cut) continue;
        const auto a = mv[m - 1].to, b = mv[m].to;
        if (std::abs(a.z() - z) > 1e-9 || std::abs(b.z() - z) > 1e-9) continue;
        const double mx = 0.5 * (a.x() + b.x()) - cx, my = 0.5 * (a.y() + b.y()) - cy;
        const double rr = std::max(std::abs(mx), std::abs(my));  // square rings
        if (rr < rMin || rr > rMax) continue;
        const double cross = mx * (b.y() - a.y()) - my * (b.x() - a.x());
        (cross < 0 ? cw : ccw) += (b - a).norm();
    }
    return {cw, ccw};
}

class CancelOnFirstReport final : public fresa::core::Progress {
protected:
    void onReport(double, std::string_view) override { requestCancel(); }
};

void expectSafe(const Replay& r)
{
    EXPECT_EQ(r.gouges, 0);
    EXPECT_EQ(r.outside, 0);
    EXPECT_EQ(r.rapidsInMaterial, 0);
    EXPECT_EQ(r.plunges, 0);
}

} // namespace

TEST(Roughing, FlatSlabIsClearedToTheFloorSafely)
{
    const RoughingInput in = slab([](double, double) { return 0.0; });
    const RoughingParams par;
    fresa::core::NullProgress progress;
    const RoughingResult res = runRoughing(in, par, progress);
    EXPECT_EQ(res.levels, 5);  // 4, 3, 2, 1, 0
    EXPECT_TRUE(res.warnings.empty()) << res.warnings.front();
    EXPECT_GT(res.cutLength, 0.0);
    ASSERT_FALSE(res.path.empty());
    EXPECT_EQ(res.path.moves.front().kind, MoveKind::Rapid);
    EXPECT_DOUBLE_EQ(res.path.moves.front().to.z(), in.clearanceZ);
    EXPECT_DOUBLE_EQ(res.path.moves.back().to.z(), in.clearanceZ);
    const Replay r = replay(in, res, par.rampAngleDeg);
    expectSafe(r);
    int left = 0;
    for (std::size_t i = 0; i < r.top.size(); ++i)
        if (std::isfinite(in.stockTop.z[i]) && r.top[i] > 1e-6) ++left;
    EXPECT_EQ(left, 0) << "material cells not cleared to the floor";
    EXPECT_DOUBLE_EQ(res.uncutArea, 0.0);
    // Every cut and link move is at one of the levels, apart from entries and lifts.
    for (const auto& m : res.path.moves)
        if (m.kind == MoveKind::Cut) {
            const double z = m.to.z();
            EXPECT_NEAR(z, std::round(z), 1e-9);
        }
    // Open slab: contours outside-in, clockwise seen from +Z (material on the right).
    const auto [cw, ccw] = turning(res, 14, 12, 4.0, 10.5, 2.0);
    EXPECT_GT(cw, 0.0);
    EXPECT_GT(cw, 19 * ccw) << "cw " << cw << " ccw " << ccw;
    // Linking stays mostly inside the level: far fewer retracts than contours.
    int retracts = 0;
    for (std::size_t m = 1; m < res.path.moves.size(); ++m)
        if (res.path.moves[m].kind == MoveKind::Rapid && res.path.moves[m].to.z() == in.clearanceZ &&
            res.path.moves[m - 1].to.z() < in.clearanceZ)
            ++retracts;
    EXPECT_LE(retracts, 2 * res.levels);
}

TEST(Roughing, IslandInAnOpenSlabIsCircledClockwise)
{
    // Island: the cutter centre must stay out of an 8 x 6 mm square (the 5 x 3 mm island
    // grown by R); its floor is the island top, level with the stock.
    const RoughingInput in = slab([](double x, double y) { return inBox(x, y, 10, 9, 18, 15) ? 5.0 : 0.0; });
    const RoughingParams par;
    fresa::core::NullProgress progress;
    const RoughingResult res = runRoughing(in, par, progress);
    EXPECT_EQ(res.levels, 5);
    const Replay r = replay(in, res, par.rampAngleDeg);
    expectSafe(r);
    // Contours hugging the island (within 1.5 mm of its forbidden square) go clockwise.
    double cw = 0, ccw = 0;
    const auto& mv = res.path.moves;
    for (std::size_t m = 1; m < mv.size(); ++m) {
        if (mv[m].kind != MoveKind::Cut) continue;
        const auto a = mv[m - 1].to, b = mv[m].to;
        if (std::abs(a.z() - 1.0) > 1e-9 || std::abs(b.z() - 1.0) > 1e-9) continue;
        const double mx = 0.5 * (a.x() + b.x()), my = 0.5 * (a.y() + b.y());
        const double gap = std::max(std::max(10 - mx, mx - 18), std::max(9 - my, my - 15));
        if (gap < 0 || gap > 1.5) continue;
        const double cross = (mx - 14) * (b.y() - a.y()) - (my - 12) * (b.x() - a.x());
        (cross < 0 ? cw : ccw) += (b - a).norm();
    }
    EXPECT_GT(cw, 20.0);
    EXPECT_GT(cw, 19 * ccw) << "cw " << cw << " ccw " << ccw;
    // Everything but the island is cleared; the island keeps its material.
    int left = 0, islandCut = 0;
    const HeightGrid& g = in.stockTop;
    for (int j = 0; j < g.ny; ++j)
        for (int i = 0; i < g.nx; ++i) {
            const std::size_t k = std::size_t(j) * g.nx + i;
            if (!std::isfinite(g.z[k])) continue;
            if (in.floor.z[k] <= 0 && r.top[k] > 1e-6) ++left;
            if (inBox(i * 0.25, j * 0.25, 11.5, 10.5, 16.5, 13.5) && r.top[k] < 5.0) ++islandCut;
        }
    EXPECT_EQ(left, 0);
    EXPECT_EQ(islandCut, 0);
}

TEST(Roughing, ClosedPocketGetsAHelixEntryAndCounterClockwiseWalls)
{
    // 20 x 20 mm of stock, top 5; the cutter centre may only go down inside a 10 x 10 mm square.
    RoughingInput in;
    in.stockTop = grid(81, 81, 0.25, [](double, double) { return 5.0; });
    in.floor = grid(81, 81, 0.25, [](double x, double y) { return inBox(x, y, 5, 5, 15, 15) ? 0.0 : 5.0; });
    in.clearanceZ = 10;
    const RoughingParams par;
    fresa::core::NullProgress progress;
    const RoughingResult res = runRoughing(in, par, progress);
    EXPECT_EQ(res.levels, 5);
    const Replay r = replay(in, res, par.rampAngleDeg);
    expectSafe(r);
    // A helix: ramp moves on a circle of the helix radius, descending.
    const double rh = 0.5 * par.helixDiameter * in.toolDiameter;
    int helixMoves = 0;
    const auto& mv = res.path.moves;
    for (std::size_t m = 1; m < mv.size(); ++m)
        if (mv[m].kind == MoveKind::Ramp && mv[m].to.z() < mv[m - 1].to.z() &&
            std::abs(std::hypot(mv[m].to.x() - 10, mv[m].to.y() - 10) - rh) < 0.3)
            ++helixMoves;
    EXPECT_GE(helixMoves, 5 * 16);
    // Its chords: each within 0.02 mm (sagitta) of the circle, and not finer than needed
    // for that (a chord of a quarter cell would make 68 moves a turn at this radius): only
    // a helix's partial first and last chords are shorter.
    int shortChords = 0;
    for (std::size_t m = 1; m < mv.size(); ++m)
        if (mv[m].kind == MoveKind::Ramp && mv[m].to.z() < mv[m - 1].to.z()) {
            const double chord = std::hypot(mv[m].to.x() - mv[m - 1].to.x(), mv[m].to.y() - mv[m - 1].to.y());
            const double mid = std::hypot(0.5 * (mv[m].to.x() + mv[m - 1].to.x()) - 10, 0.5 * (mv[m].to.y() + mv[m - 1].to.y()) - 10);
            if (std::abs(mid - rh) > 0.3) continue;
            EXPECT_LE(rh - mid, 0.02 + 1e-9);
            if (chord < 0.3) ++shortChords;
        }
    EXPECT_LE(shortChords, 2 * res.levels);
    // Walls: the contours near the pocket boundary run counter-clockwise.
    const auto [cw, ccw] = turning(res, 10, 10, 3.5, 5.0, 3.0);
    EXPECT_GT(ccw, 30.0);
    EXPECT_GT(ccw, 19 * cw) << "cw " << cw << " ccw " << ccw;
    int left = 0;
    for (std::size_t i = 0; i < r.top.size(); ++i)
        if (in.floor.z[i] <= 0 && r.top[i] > 1e-6) ++left;
    EXPECT_EQ(left, 0);
}

TEST(Roughing, PocketTooNarrowForAnyEntryIsSkippedWithAWarning)
{
    RoughingInput in;
    in.stockTop = grid(41, 41, 0.25, [](double, double) { return 5.0; });
    in.floor = grid(41, 41, 0.25, [](double x, double y) { return inBox(x, y, 4.5, 4.5, 5.0, 5.0) ? 0.0 : 5.0; });
    in.clearanceZ = 10;
    fresa::core::NullProgress progress;
    const RoughingResult res = runRoughing(in, {}, progress);
    EXPECT_EQ(res.levels, 0);
    EXPECT_EQ(res.path.length(MoveKind::Cut), 0.0);
    ASSERT_FALSE(res.warnings.empty());
    EXPECT_NE(res.warnings.back().find("skipped"), std::string::npos) << res.warnings.back();
    EXPECT_NEAR(res.uncutArea, 9 * 5 * 0.0625, 1e-9);  // 3 x 3 cells on 5 levels
}

TEST(Roughing, FluteLengthLimitsTheLevelsAndWarns)
{
    RoughingInput in = slab([](double, double) { return 0.0; });
    in.fluteLength = 2.5;
    RoughingParams par;
    fresa::core::NullProgress progress;
    const RoughingResult res = runRoughing(in, par, progress);
    EXPECT_EQ(res.levels, 3);  // 4, 3 and the limit 2.5
    ASSERT_FALSE(res.warnings.empty());
    EXPECT_NE(res.warnings.front().find("flute"), std::string::npos);
    double lowest = 1e9;
    for (const auto& m : res.path.moves) lowest = std::min(lowest, m.to.z());
    EXPECT_NEAR(lowest, 2.5, 1e-9);
    EXPECT_GT(res.uncutArea, 0.0);
    expectSafe(replay(in, res, par.rampAngleDeg));
}

TEST(Roughing, LargeStepoverStillCoversTheRidge)
{
    const RoughingInput in = slab([](double x, double y) { return inBox(x, y, 10, 9, 18, 15) ? 5.0 : 0.0; });
    RoughingParams par;
    par.stepover = 0.9;
    par.stepdown = 2.5;
    fresa::core::NullProgress progress;
    const RoughingResult res = runRoughing(in, par, progress);
    const Replay r = replay(in, res, par.rampAngleDeg);
    expectSafe(r);
    int left = 0;
    for (std::size_t i = 0; i < r.top.size(); ++i)
        if (std::isfinite(in.stockTop.z[i]) && in.floor.z[i] <= 0 && r.top[i] > 1e-6) ++left;
    EXPECT_EQ(left, 0) << res.uncutArea;
}

TEST(Roughing, ParametersOutOfRangeAreUsageErrors)
{
    const RoughingInput in = slab([](double, double) { return 0.0; });
    fresa::core::NullProgress progress;
    auto with = [&](const std::function<void(RoughingParams&)>& f) {
        RoughingParams p;
        f(p);
        return p;
    };
    using fresa::core::UsageError;
    EXPECT_THROW(runRoughing(in, with([](auto& p) { p.stepdown = 0; }), progress), UsageError);
    EXPECT_THROW(runRoughing(in, with([](auto& p) { p.stepdown = 13; }), progress), UsageError);  // > flutes
    EXPECT_THROW(runRoughing(in, with([](auto& p) { p.stepover = 1.5; }), progress), UsageError);
    EXPECT_THROW(runRoughing(in, with([](auto& p) { p.stepover = 0; }), progress), UsageError);
    EXPECT_THROW(runRoughing(in, with([](auto& p) { p.rampAngleDeg = 45; }), progress), UsageError);
    EXPECT_THROW(runRoughing(in, with([](auto& p) { p.helixDiameter = 2.5; }), progress), UsageError);
    EXPECT_THROW(runRoughing(in, with([](auto& p) { p.levelClearance = 0; }), progress), UsageError);
    const auto& table = fresa::cam::roughingParamTable();
    for (const char* flag : {"stepdown", "rough-stepover", "ramp-angle", "helix-diameter", "level-clearance"})
        EXPECT_TRUE(table.contains(flag)) << flag;
}

TEST(Roughing, MismatchedOrMalformedGridsAreInputErrors)
{
    fresa::core::NullProgress progress;
    using fresa::core::InputError;
    RoughingInput in = slab([](double, double) { return 0.0; });
    RoughingInput bad = in;
    bad.floor = grid(112, 97, 0.25, [](double, double) { return 0.0; });
    EXPECT_THROW(runRoughing(bad, {}, progress), InputError);
    bad = in;
    bad.floor.x0 = 0.1;
    EXPECT_THROW(runRoughing(bad, {}, progress), InputError);
    bad = in;
    bad.stockTop.z.pop_back();
    EXPECT_THROW(runRoughing(bad, {}, progress), InputError);
    bad = in;
    bad.floor.z[7] = std::nan("");
    EXPECT_THROW(runRoughing(bad, {}, progress), InputError);
    bad = in;
    bad.clearanceZ = 4;  // below the stock top
    EXPECT_THROW(runRoughing(bad, {}, progress), InputError);
    bad = in;
    bad.toolDiameter = 0.5;  // two cells: too coarse a grid
    EXPECT_THROW(runRoughing(bad, {}, progress), InputError);
}

TEST(Roughing, DeterministicAndCancellable)
{
    const RoughingInput in = slab([](double x, double y) { return inBox(x, y, 10, 9, 18, 15) ? 5.0 : 0.0; });
    fresa::core::NullProgress progress;
    const RoughingResult a = runRoughing(in, {}, progress);
    const RoughingResult b = runRoughing(in, {}, progress);
    ASSERT_EQ(a.path.moves.size(), b.path.moves.size());
    for (std::size_t i = 0; i < a.path.moves.size(); ++i) {
        EXPECT_EQ(a.path.moves[i].kind, b.path.moves[i].kind);
        EXPECT_EQ(a.path.moves[i].to, b.path.moves[i].to);
    }
    EXPECT_EQ(a.uncutArea, b.uncutArea);
    CancelOnFirstReport cancel;
    EXPECT_THROW(runRoughing(in, {}, cancel), fresa::core::Cancelled);
}

namespace {

struct ShankContacts {
    int samples = 0;      ///< move samples whose cutter column above the flutes meets material
    double worst = 0;     ///< mm, highest material above the flutes at such a sample
    double worstZ = 0;    ///< mm, the tool tip height there
};

/// Replays the toolpath on a fine height field (cell `fine`, the stock top copied from the
/// nearest grid cell) inside the window [x0, x1] x [y0, y1], moves sampled every fine/2:
/// at each sample, the material within the cutter radius standing more than `flute` above
/// the tool tip is met by the shank (as wide as the cutter, it does not cut; counted when
/// within the radius less 0.01 mm) and stays, the rest within the radius is lowered to
/// the tip. Finer than the
/// planner's grid, it sees the slivers a pass leaves between two cell centres.
ShankContacts shankContacts(const RoughingInput& in, const RoughingResult& res, double flute, double x0, double x1,
                            double y0, double y1, double fine)
{
    const HeightGrid& g = in.stockTop;
    const double R = 0.5 * in.toolDiameter;
    const int nx = int(std::ceil((x1 - x0) / fine)) + 1, ny = int(std::ceil((y1 - y0) / fine)) + 1;
    std::vector<double> top(std::size_t(nx) * ny);
    for (int j = 0; j < ny; ++j)
        for (int i = 0; i < nx; ++i) {
            const long ci = std::clamp(std::lround((x0 + i * fine - g.x0) / g.cell), 0L, long(g.nx) - 1);
            const long cj = std::clamp(std::lround((y0 + j * fine - g.y0) / g.cell), 0L, long(g.ny) - 1);
            top[std::size_t(j) * nx + i] = g.z[std::size_t(cj) * g.nx + std::size_t(ci)];
        }
    ShankContacts out;
    const auto& mv = res.path.moves;
    const long rr = long(std::ceil(R / fine)) + 1;
    for (std::size_t m = 1; m < mv.size(); ++m) {
        const auto a = mv[m - 1].to, b = mv[m].to;
        const int steps = std::max(1, int(std::ceil((b - a).norm() / (0.5 * fine))));
        for (int s = 0; s <= steps; ++s) {
            const auto p = a + (b - a) * (double(s) / steps);
            if (p.x() < x0 - R || p.x() > x1 + R || p.y() < y0 - R || p.y() > y1 + R) continue;
            const long ci = std::lround((p.x() - x0) / fine), cj = std::lround((p.y() - y0) / fine);
            double over = 0;
            for (long j = std::max(0L, cj - rr); j <= std::min(long(ny) - 1, cj + rr); ++j)
                for (long i = std::max(0L, ci - rr); i <= std::min(long(nx) - 1, ci + rr); ++i) {
                    const double dx = x0 + i * fine - p.x(), dy = y0 + j * fine - p.y();
                    const double d2 = dx * dx + dy * dy;
                    double& t = top[std::size_t(j) * nx + std::size_t(i)];
                    if (d2 > R * R) continue;
                    if (t > p.z() + flute + 1e-6) {
                        // Above the flutes: the shank meets it (0.01 mm of tangency
                        // allowed) and does not cut it.
                        if (d2 <= (R - 0.01) * (R - 0.01)) over = std::max(over, t - p.z() - flute);
                    } else if (t > p.z()) {
                        t = p.z();
                    }
                }
            if (over > 0) {
                ++out.samples;
                if (over > out.worst) out.worst = over, out.worstZ = p.z();
            }
        }
    }
    return out;
}

} // namespace

// A pass of a deeper level must not reach beside a cliff further than the passes of the
// levels above: the sliver they left there stands at their height, and the shank above the
// flutes would rub it (fresa verify of the kitten: 0.06 mm^3 at a holder cliff, where the
// clean-up of a strip two cells wide put the cutter centre on the cells next to the cliff,
// a quarter cell nearer than the contours of the levels above, with material 15 mm above).
// Here a slab (top 20) has a cliff at x <= 5 (floor 19) and a strip two cells wide beside
// it (floor 0) that opens at y < 10 into a pocket (floor 0); right of the strip, floor 5.
// Above 5 the contours run a quarter cell off the cliff's cells; below, only clean-up cuts
// reach the strip, more than 12 mm below the cliff's top.
TEST(Roughing, DeeperPassesStayWithinTheBandOfTheLevelsAboveBesideACliff)
{
    RoughingInput in;
    in.stockTop = grid(97, 97, 0.25, [](double x, double y) { return inBox(x, y, 2, 2, 20, 22) ? 20.0 : kNoMaterial; });
    in.floor = grid(97, 97, 0.25, [](double x, double y) {
        if (x < 5.1) return 19.0;
        if (x < 5.6 || y < 10) return 0.0;
        return 5.0;
    });
    in.toolDiameter = 3.0;
    in.clearanceZ = 25.0;
    in.fluteLength = 100.0;  // as the job passes it: the depth is not limited by the flutes
    RoughingParams p;
    p.stepdown = 1.5;
    fresa::core::Progress prog;
    const RoughingResult res = runRoughing(in, p, prog);
    expectSafe(replay(in, res, p.rampAngleDeg));

    // The strip is cleared below the floor of its right-hand side (it is not simply skipped).
    double stripCut = 0;
    const auto& mv = res.path.moves;
    for (std::size_t m = 1; m < mv.size(); ++m) {
        const auto a = mv[m - 1].to, b = mv[m].to;
        if (mv[m].kind == MoveKind::Cut && b.z() < 4.5 && a.z() < 4.5 && std::min(a.y(), b.y()) > 12 &&
            std::max(a.x(), b.x()) < 5.6)
            stripCut += (b - a).norm();
    }
    EXPECT_GT(stripCut, 5.0);

    // With the real 12 mm flutes, nothing above them meets material left by earlier moves.
    const ShankContacts sc = shankContacts(in, res, 12.0, 2.5, 7.5, 9.0, 23.0, 0.025);
    EXPECT_EQ(sc.samples, 0) << "material up to " << sc.worst << " mm above the flutes at tip z = " << sc.worstZ;
}
