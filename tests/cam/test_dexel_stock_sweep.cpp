// Tests of the tri-dexel cut path against a brute-force sampled sweep, and its bookkeeping (volumes, threads).
// SPDX-License-Identifier: GPL-3.0-or-later
//
// DexelStock::cut() skips rays three ways before the exact per-ray interval (bricks whose
// occupancy bits miss, rays whose material misses the primitive's box range, rays whose
// material misses a cheap superset of the interval), and runs a move on twelve (grid,
// brick-row class) parts in parallel with the row sums reduced in a fixed order. These
// tests check that the result is still the exact sweep (sampled brute force: a point is
// material when it was in the stock and no tool position of the move holds it), that the
// returned volumes add up to the volume drop, and that the thread count changes nothing.
#include "fresa/cam/dexel_stock.hpp"

#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include <cmath>
#include <numbers>
#include <random>
#include <vector>

namespace fresa::cam {
namespace {

using core::Vec3;
constexpr double kPi = std::numbers::pi;

SimCutter cutterOf(CutterShape shape)
{
    SimCutter c;
    c.shape = shape;
    c.diameter = 2.0;
    c.cornerRadius = shape == CutterShape::Bull ? 0.4 : shape == CutterShape::Ball ? 1.0 : 0.0;
    c.fluteLength = 4.0;
    c.shankDiameter = 2.0;
    return c;
}

/// Whether q (tool frame: tip at the origin, axis +Z) lies inside the cutter's flutes.
bool inTool(const SimCutter& c, const Vec3& q)
{
    const double R = c.diameter / 2, z = q.z(), rho = std::hypot(q.x(), q.y());
    if (z < 0 || z > c.fluteLength) return false;
    switch (c.shape) {
    case CutterShape::Flat: return rho <= R;
    case CutterShape::Ball: return z >= R ? rho <= R : (q - Vec3(0, 0, R)).norm() <= R;
    case CutterShape::Bull: {
        const double rc = c.cornerRadius, a0 = R - rc;
        if (z >= rc) return rho <= R;
        const double dz = rc - z;
        return rho <= a0 + std::sqrt(std::max(0.0, rc * rc - dz * dz));
    }
    }
    return false;
}

struct Move {
    gcode::Vec4 from, to;
};

/// A move sampled for the brute force: 400 tool positions (tip in work coordinates and
/// the angle's cosine and sine), 5 micrometres apart or closer for 2 mm moves.
struct SampledMove {
    std::vector<Vec3> tip;
    std::vector<double> c, s;
    double x0 = 0, x1 = 0;
};

SampledMove sample(const SimCutter& cutter, const Move& m, int n = 400)
{
    SampledMove out;
    for (int k = 0; k <= n; ++k) {
        const double t = static_cast<double>(k) / n;
        out.tip.emplace_back(m.from.x + t * (m.to.x - m.from.x), m.from.y + t * (m.to.y - m.from.y),
                             m.from.z + t * (m.to.z - m.from.z));
        const double a = (m.from.a + t * (m.to.a - m.from.a)) * kPi / 180;
        out.c.push_back(std::cos(a));
        out.s.push_back(std::sin(a));
    }
    const double reach = cutter.fluteLength + cutter.diameter;
    out.x0 = std::min(m.from.x, m.to.x) - reach;
    out.x1 = std::max(m.from.x, m.to.x) + reach;
    return out;
}

/// Brute force: p (stock frame) is swept by the move when a sampled tool position holds
/// it; the tool at angle a sees the stock point at Rx(a) p (work coordinates).
bool sweptBy(const SimCutter& cutter, const SampledMove& m, const Vec3& p)
{
    if (p.x() < m.x0 || p.x() > m.x1) return false;
    const double reach2 = std::pow(cutter.fluteLength + cutter.diameter, 2);
    for (std::size_t k = 0; k < m.tip.size(); ++k) {
        const Vec3 q = Vec3(p.x(), m.c[k] * p.y() - m.s[k] * p.z(), m.s[k] * p.y() + m.c[k] * p.z()) - m.tip[k];
        if (q.squaredNorm() <= reach2 && inTool(cutter, q)) return true;
    }
    return false;
}

/// Random moves that cut into a cylinder of radius 6 (stock frame along X): fixed-A
/// linear moves in every direction (some nearly along an axis, where the exact interval
/// takes its degenerate branches), plunges, and moves that turn A.
std::vector<Move> randomMoves(std::mt19937& rng, int count, bool rotate)
{
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    std::vector<Move> moves;
    for (int i = 0; i < count; ++i) {
        const double a = 180 * u(rng);
        const Vec3 p0(10 + 3 * u(rng), 2.5 * u(rng), 4.5 + 1.2 * u(rng));
        Vec3 d(u(rng), u(rng), 0.4 * u(rng));
        if (i % 4 == 1) d = Vec3(u(rng), 1e-4 * u(rng), 0.0);   // nearly along X
        if (i % 4 == 2) d = Vec3(1e-4 * u(rng), u(rng), 1e-5);  // nearly along Y
        if (i % 7 == 3) d = Vec3(0, 0, -1);                      // plunge
        const Vec3 p1 = p0 + 2.0 * d;
        const double a1 = rotate ? a + 40 * u(rng) : a;
        moves.push_back({{p0.x(), p0.y(), p0.z(), a}, {p1.x(), p1.y(), p1.z(), a1}});
    }
    return moves;
}

/// Points sampled along random rays of every grid: each classified by the dexel stock
/// (inside an interval of its ray) and by brute force must agree, except within `eps`
/// (mm) of a dexel interval end (sampling, chord and bull-corner tolerances).
void expectMatchesBruteForce(const DexelStock& s, const SimCutter& c, const std::vector<Move>& moves,
                             double radius, double eps, std::mt19937& rng)
{
    const auto n = s.gridSize();
    const core::BoundingBox b = s.bounds();
    const double h = s.resolution();
    std::vector<SampledMove> sampled;
    for (const Move& m : moves) sampled.push_back(sample(c, m));
    int compared = 0, removedSeen = 0;
    for (int d = 0; d < 3; ++d) {
        const int a1 = (d + 1) % 3, a2 = (d + 2) % 3;
        std::uniform_int_distribution<int> r1(0, n[a1] - 1), r2(0, n[a2] - 1);
        for (int k = 0; k < 50; ++k) {
            const int i1 = r1(rng), i2 = r2(rng);
            const auto ivs = s.rayIntervals(d, i1, i2);
            Vec3 o = Vec3::Zero();
            o[a1] = b.min[a1] + (i1 + 0.5) * h;
            o[a2] = b.min[a2] + (i2 + 0.5) * h;
            for (double t = b.min[d]; t <= b.max[d]; t += 0.047) {
                Vec3 p = o;
                p[d] = t;
                bool nearEnd = false, dexel = false;
                double nearest = 1e9;
                for (const auto& iv : ivs) {
                    nearest = std::min({nearest, std::abs(t - iv.lo), std::abs(t - iv.hi)});
                    if (std::abs(t - iv.lo) < eps || std::abs(t - iv.hi) < eps) nearEnd = true;
                    if (t >= iv.lo && t <= iv.hi) dexel = true;
                }
                const bool inStock = p.x() >= 0 && p.x() <= 20 && std::hypot(p.y(), p.z()) <= radius;
                // Points near the stock's own surface are sampled at the resolution across it.
                if (nearEnd || std::abs(std::hypot(p.y(), p.z()) - radius) < 2 * h) continue;
                bool swept = false;
                for (const SampledMove& m : sampled)
                    if (sweptBy(c, m, p)) {
                        swept = true;
                        break;
                    }
                const bool expected = inStock && !swept;
                if (inStock && swept) ++removedSeen;
                ++compared;
                ASSERT_EQ(dexel, expected) << "grid " << d << " ray (" << i1 << ", " << i2 << ") at t = " << t << ", "
                                           << nearest << " mm from the nearest dexel end";
            }
        }
    }
    EXPECT_GT(compared, 8000);
    EXPECT_GT(removedSeen, 200);  // the rays do pass through the cuts
}

class DexelSweepShapes : public ::testing::TestWithParam<CutterShape> {};

TEST_P(DexelSweepShapes, FixedAngleMovesMatchBruteForce)
{
    std::mt19937 rng(11 + static_cast<int>(GetParam()));
    const SimCutter c = cutterOf(GetParam());
    DexelStock s = DexelStock::cylinder(12, 20, 0.1);
    const auto moves = randomMoves(rng, 16, false);
    for (const Move& m : moves) s.cut(c, m.from, m.to, 0.005);
    // Without A motion the sweep is exact per ray, but the bull corner is spheres
    // (scallop <= resolution / 4).
    expectMatchesBruteForce(s, c, moves, 6.0, GetParam() == CutterShape::Bull ? 0.03 : 0.006, rng);
}

TEST_P(DexelSweepShapes, TurningMovesMatchBruteForce)
{
    std::mt19937 rng(23 + static_cast<int>(GetParam()));
    const SimCutter c = cutterOf(GetParam());
    DexelStock s = DexelStock::cylinder(12, 20, 0.1);
    const auto moves = randomMoves(rng, 8, true);
    for (const Move& m : moves) s.cut(c, m.from, m.to, 0.005);
    // Helix chords within the chord tolerance (0.005 mm), bull corner scallop as above.
    expectMatchesBruteForce(s, c, moves, 6.0, GetParam() == CutterShape::Bull ? 0.035 : 0.006, rng);
}

// A flat end turning with A is swept with the mid-step axis: at a step's ends its rim is
// off along the axis by R sin(dtheta / 2). The steps keep that within a quarter of the
// chord tolerance (the old split, by the sagitta alone, left up to 0.04 mm here). Every
// dexel end inside the stock must lie within the tolerance (plus the brute force's own
// sampling) of the brute-force boundary.
TEST(DexelSweep, FlatEndOnTurningMovesStaysWithinTheChordTolerance)
{
    SimCutter c = cutterOf(CutterShape::Flat);
    c.diameter = 4.0;  // R = 2: a long lever for the rim
    const double tol = 0.005, h = 0.1;
    DexelStock s = DexelStock::cylinder(12, 20, h);
    const std::vector<Move> moves{{{10.0, 2.0, 4.2, 0.0}, {10.6, 2.0, 4.0, 35.0}}};
    for (const Move& m : moves) s.cut(c, m.from, m.to, tol);
    // 4000 positions: the rim sweeps 0.0009 mm between two (400 would leave 0.009 mm).
    const SampledMove sm = sample(c, moves[0], 4000);
    const auto n = s.gridSize();
    const core::BoundingBox b = s.bounds();
    const double eps = tol + 0.0005;
    int checked = 0;
    auto material = [&](const Vec3& p) {
        return p.x() >= 0 && p.x() <= 20 && std::hypot(p.y(), p.z()) <= 6.0 && !sweptBy(c, sm, p);
    };
    for (int d = 0; d < 3; ++d) {
        const int a1 = (d + 1) % 3, a2 = (d + 2) % 3;
        for (int i2 = 0; i2 < n[a2]; i2 += 2)
            for (int i1 = 0; i1 < n[a1]; i1 += 2) {
                Vec3 o = Vec3::Zero();
                o[a1] = b.min[a1] + (i1 + 0.5) * h;
                o[a2] = b.min[a2] + (i2 + 0.5) * h;
                if (o.x() < 6 || o.x() > 15) continue;  // the rays of X run through the cut anyway
                const auto ivs = s.rayIntervals(d, i1, i2);
                for (std::size_t k = 0; k < ivs.size(); ++k)
                    for (int side = 0; side < 2; ++side) {
                        const double t = side ? ivs[k].hi : ivs[k].lo;
                        Vec3 p = o;
                        p[d] = t;
                        // Ends on the stock's own surface are sampled across it at h.
                        if (std::abs(std::hypot(p.y(), p.z()) - 6.0) < 2 * h || p.x() < 2 * h || p.x() > 20 - 2 * h)
                            continue;
                        if (ivs[k].hi - ivs[k].lo < 2 * eps) continue;
                        // Within eps of the true boundary (in 3-D: along a grazing ray the
                        // distance along it is much longer): a plane within eps of p is
                        // crossed by one of the axis offsets of sqrt(3) eps.
                        bool in = false, out = false;
                        for (int ax = 0; ax < 3; ++ax)
                            for (double sg : {-1.0, 1.0}) {
                                Vec3 q = p;
                                q[ax] += sg * std::sqrt(3.0) * eps;
                                (material(q) ? in : out) = true;
                            }
                        EXPECT_TRUE(in && out) << "grid " << d << " ray (" << i1 << ", " << i2 << ") end " << t;
                        ++checked;
                    }
            }
    }
    EXPECT_GT(checked, 300);
}

TEST_P(DexelSweepShapes, RemovedVolumesAddUpToTheVolumeDrop)
{
    std::mt19937 rng(5 + static_cast<int>(GetParam()));
    const SimCutter c = cutterOf(GetParam());
    // Fine enough that moves span several 8 x 8 ray bricks in both classes.
    DexelStock s = DexelStock::cylinder(12, 20, 0.05);
    double removed = 0.0;
    const double before = s.volume();
    for (const Move& m : randomMoves(rng, 30, GetParam() != CutterShape::Flat)) {
        const double v0 = s.volume();
        const double r = s.cut(c, m.from, m.to, 0.01);
        EXPECT_NEAR(r, v0 - s.volume(), 1e-9 * before);
        removed += r;
    }
    EXPECT_GT(removed, 50.0);
    EXPECT_NEAR(removed, before - s.volume(), 1e-8 * before);
}

// A move without A motion is swept in one exact step whatever its length: a long level
// move (the radial constraint a line against a capsule) and a long ramp (the general
// polygon-ellipse interval) must leave the same material as the same moves cut in eight
// pieces (each its own exact sweep; their union is the same set).
TEST_P(DexelSweepShapes, LongStraightMovesMatchTheirPieces)
{
    const SimCutter c = cutterOf(GetParam());
    const std::vector<Move> moves = {
        {{1.0, -3.0, 4.6, 30.0}, {19.0, 2.5, 4.6, 30.0}},    // level, diagonal
        {{2.0, -3.0, 5.5, -50.0}, {18.0, 2.0, 3.5, -50.0}},  // ramp
        {{17.0, 3.0, 5.2, 100.0}, {3.0, 2.9, 4.9, 100.0}},   // nearly along X, slightly down
    };
    DexelStock whole = DexelStock::cylinder(12, 20, 0.1), pieces = whole;
    for (const Move& m : moves) {
        EXPECT_GT(whole.cut(c, m.from, m.to, 0.005), 1.0);
        constexpr int kPieces = 8;
        for (int k = 0; k < kPieces; ++k) {
            auto at = [&](double t) {
                return gcode::Vec4{m.from.x + t * (m.to.x - m.from.x), m.from.y + t * (m.to.y - m.from.y),
                                   m.from.z + t * (m.to.z - m.from.z), m.from.a};
            };
            pieces.cut(c, at(static_cast<double>(k) / kPieces), at(static_cast<double>(k + 1) / kPieces), 0.005);
        }
    }
    EXPECT_NEAR(whole.volume(), pieces.volume(), 1e-6 * whole.volume());
    const auto n = whole.gridSize();
    int changed = 0;
    for (int d = 0; d < 3; ++d)
        for (int i2 = 0; i2 < n[(d + 2) % 3]; ++i2)
            for (int i1 = 0; i1 < n[(d + 1) % 3]; ++i1) {
                const auto a = whole.rayIntervals(d, i1, i2), b = pieces.rayIntervals(d, i1, i2);
                ASSERT_EQ(a.size(), b.size()) << d << " " << i1 << " " << i2;
                changed += a.size() != 1 ? 1 : 0;
                for (std::size_t k = 0; k < a.size(); ++k) {
                    ASSERT_NEAR(a[k].lo, b[k].lo, 1e-4) << d << " " << i1 << " " << i2;
                    ASSERT_NEAR(a[k].hi, b[k].hi, 1e-4) << d << " " << i1 << " " << i2;
                }
            }
    EXPECT_GT(changed, 500);  // the moves split many rays
}

INSTANTIATE_TEST_SUITE_P(Shapes, DexelSweepShapes,
                         ::testing::Values(CutterShape::Flat, CutterShape::Ball, CutterShape::Bull));

TEST(DexelSweep, ResultDoesNotDependOnTheThreadCount)
{
    std::mt19937 rng(77);
    auto moves = randomMoves(rng, 20, false);
    const auto turning = randomMoves(rng, 10, true);
    moves.insert(moves.end(), turning.begin(), turning.end());
    auto run = [&](int threads, std::vector<double>& volumes) {
        tbb::global_control limit(tbb::global_control::max_allowed_parallelism, threads);
        DexelStock s = DexelStock::cylinder(12, 20, 0.05);
        int k = 0;
        for (const Move& m : moves) volumes.push_back(s.cut(cutterOf(static_cast<CutterShape>(k++ % 3)), m.from, m.to));
        // The fixed frame of an end setup (tool along stock +X, the top end).
        Eigen::Matrix3d rot;
        rot << 0, 0, -1, 0, 1, 0, 1, 0, 0;
        volumes.push_back(s.cut(cutterOf(CutterShape::Ball), Vec3(-1, -2, 20.5), Vec3(1.5, 2, 19.8), rot, Vec3::Zero()));
        return s;
    };
    std::vector<double> v1, v4;
    const DexelStock one = run(1, v1);
    const DexelStock four = run(4, v4);
    ASSERT_EQ(v1.size(), v4.size());
    for (std::size_t i = 0; i < v1.size(); ++i) EXPECT_EQ(v1[i], v4[i]) << i;  // bit for bit
    EXPECT_GT(v1.back(), 0.1);
    const auto n = one.gridSize();
    for (int d = 0; d < 3; ++d)
        for (int i2 = 0; i2 < n[(d + 2) % 3]; ++i2)
            for (int i1 = 0; i1 < n[(d + 1) % 3]; ++i1) {
                const auto a = one.rayIntervals(d, i1, i2), b = four.rayIntervals(d, i1, i2);
                ASSERT_EQ(a.size(), b.size()) << d << " " << i1 << " " << i2;
                for (std::size_t k = 0; k < a.size(); ++k) {
                    ASSERT_EQ(a[k].lo, b[k].lo);
                    ASSERT_EQ(a[k].hi, b[k].hi);
                }
            }
}

} // namespace
} // namespace fresa::cam
