// SPDX-License-Identifier: GPL-3.0-or-later
// Continuous rotary finishing (rotary.hpp): the per-angle culling changes no drop-cutter
// answer, the line index (radial_index.hpp) answers as the per-angle DropCutter bit for bit; the spiral follows known shapes, turns one way, advances X by the scallop
// stepover and keeps the shank and the holder off the material.
#include "fresa/cam/rotary.hpp"
#include "fresa/core/io.hpp"

#include "test_shapes.hpp"
#include "test_support.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>
#include <limits>
#include <numbers>
#include <random>
#include <vector>

using namespace fresa;
using namespace fresa::cam;
using core::Vec3;

namespace {

/// A cylinder along +X from x0 to x1, radius r.
core::Mesh cylinderX(double r, double x0, double x1, int segments = 128)
{
    core::Mesh m = test::cylinder(r, x1 - x0, segments).mesh;
    for (auto& v : m.vertices) v = Vec3(v.z() + x0, v.x(), v.y());
    return m;
}

core::Mesh turned(const core::Mesh& m, double aDeg)
{
    const double a = aDeg * std::numbers::pi / 180, c = std::cos(a), s = std::sin(a);
    core::Mesh out = m;
    for (auto& v : out.vertices) v = Vec3(v.x(), c * v.y() - s * v.z(), s * v.y() + c * v.z());
    return out;
}

RotaryInput basicInput(const core::Mesh& target, double x0, double x1, double outer)
{
    RotaryInput in;
    in.target = &target;
    in.cutter = ballCutter(1.0);
    in.shankDiameter = 1.0;
    in.holderDiameter = 1.0;
    in.stickout = 100;
    in.x0 = x0;
    in.x1 = x1;
    in.outerRadius = outer;
    in.clearanceZ = outer + 5;
    return in;
}


/// The box and cylinder of CullingChangesNoAnswer: triangles at every distance from the axis.
core::Mesh boxAndCylinder()
{
    core::Mesh m = test::boxMesh({-5, 3, -4}, {25, 12, 9});
    const core::Mesh c = cylinderX(6, 2, 20, 40);
    const auto base = static_cast<core::Index>(m.vertices.size());
    for (const auto& v : c.vertices) m.addVertex(v);
    for (std::size_t f = 0; f < c.faceCount(); ++f) {
        const auto idx = c.face(f);
        m.addTriangle(idx[0] + base, idx[1] + base, idx[2] + base);
    }
    return m;
}

/// A soup of small random triangles around the axis (sliver, vertical and coincident ones
/// included): many overlapping candidates, ties between tops, edges shared by copies.
core::Mesh triangleSoup(unsigned seed, int count)
{
    std::mt19937 rng(seed);
    std::uniform_real_distribution<double> ux(-10, 10), ur(2, 12), ua(0, 2 * std::numbers::pi), ud(-1.5, 1.5);
    core::Mesh m;
    for (int i = 0; i < count; ++i) {
        const double x = ux(rng), r = ur(rng), a = ua(rng);
        const Vec3 p(x, r * std::cos(a), r * std::sin(a));
        Vec3 q = p + Vec3(ud(rng), ud(rng), ud(rng)), w = p + Vec3(ud(rng), ud(rng), ud(rng));
        if (i % 17 == 0) w = p + Vec3(0, 0, 1.0);                   // vertical
        if (i % 23 == 0) w = 0.5 * (p + q) + Vec3(0, 1e-9, 0);      // sliver
        const auto i0 = m.addVertex(p), i1 = m.addVertex(q), i2 = m.addVertex(w);
        m.addTriangle(i0, i1, i2);
        if (i % 11 == 0) m.addTriangle(i0, i2, i1);                 // the same triangle again, turned over
    }
    return m;
}

std::uint64_t bits(double v) { return std::bit_cast<std::uint64_t>(v); }

/// lineAt / lineBetween against at / between at random X, for several cutters and floors:
/// the same bits. Returns the number of comparisons.
int compareLineWithGrid(const RadialDrop& rd, double xlo, double xhi, int angleStride, int positions, unsigned seed)
{
    std::mt19937 rng(seed);
    std::uniform_real_distribution<double> ux(xlo, xhi);
    const double R = rd.reach();
    const Cutter cutters[] = {ballCutter(2 * R), flatCutter(2 * R), bullCutter(2 * R, 0.4 * R), ballCutter(R)};
    int compared = 0;
    const auto check = [&](const DropCutter& grid, LineDropCutter& line, double x, const char* what, double angle) {
        for (const Cutter& cut : cutters)
            for (const double floor : {-std::numeric_limits<double>::infinity(), 0.0, 7.5}) {
                const double g = grid.drop(cut, x, 0.0, floor), l = line.drop(cut, x, floor);
                EXPECT_EQ(bits(l), bits(g)) << what << " angle " << angle << " x " << x << ": " << l << " vs " << g;
                ++compared;
            }
    };
    for (int j = 0; j < rd.anglesPerTurn(); j += angleStride) {
        const DropCutter grid = rd.at(j);
        LineDropCutter line = rd.lineAt(j);
        for (int i = 0; i < positions; ++i) check(grid, line, ux(rng), "at", rd.angleDeg(j));
        const double frac = (j % 3 + 1) / 4.0;
        const DropCutter gridMid = rd.between(j, frac);
        // Only the queried X, as the refinement builds it.
        std::vector<double> xs(static_cast<std::size_t>(positions));
        for (auto& x : xs) x = ux(rng);
        std::sort(xs.begin(), xs.end());
        LineDropCutter lineMid = rd.lineBetween(j, frac, xs);
        for (const double x : xs) check(gridMid, lineMid, x, "between", rd.angleDeg(j) + frac * 360.0 / rd.anglesPerTurn());
    }
    return compared;
}

} // namespace

TEST(RadialDrop, CullingChangesNoAnswer)
{
    // An off-centre box and a cylinder: triangles at every distance from the axis.
    const core::Mesh m = boxAndCylinder();
    const RadialDrop rd(m, 1.5, 90);
    std::mt19937 rng(7);
    std::uniform_real_distribution<double> ux(-8, 28);
    int compared = 0;
    for (int j = 0; j < 90; j += 7) {
        const DropCutter full(turned(m, rd.angleDeg(j)));
        const DropCutter culled = rd.at(j);
        EXPECT_LT(rd.triangleCount(j), m.faceCount());
        for (int i = 0; i < 40; ++i) {
            const double x = ux(rng);
            for (const Cutter& cut : {ballCutter(1.0), flatCutter(3.0), bullCutter(2.0, 0.5)}) {
                // Contacts above the axis (the tool's side) are all kept; the far side,
                // below the axis, is left out on purpose (the tip never goes there).
                const double f = full.drop(cut, x, 0.0, -1e9), k = culled.drop(cut, x, 0.0, -1e9);
                if (f >= 0)
                    EXPECT_DOUBLE_EQ(k, f) << "angle " << rd.angleDeg(j) << " x " << x;
                else
                    EXPECT_LE(k, f);
                ++compared;
            }
        }
    }
    EXPECT_EQ(compared, 13 * 40 * 3);
    // Between two indices: the union of their triangles answers as the whole mesh does.
    for (int j = 0; j < 90; j += 11)
        for (const double frac : {0.25, 0.5, 0.75}) {
            const DropCutter full(turned(m, (j + frac) * 4.0));
            const DropCutter mid = rd.between(j, frac);
            for (int i = 0; i < 20; ++i) {
                const double x = ux(rng);
                const double f = full.drop(ballCutter(1.0), x, 0.0, -1e9);
                if (f >= 0) {
                    EXPECT_DOUBLE_EQ(mid.drop(ballCutter(1.0), x, 0.0, -1e9), f) << j << " + " << frac;
                }
            }
        }
}

TEST(RadialDrop, CullingOnKittenAgreesWithTheWholeMesh)
{
    FRESA_REQUIRE_SHARED_MESHES(dir);
    core::Mesh m = core::readMesh(dir / "kitten.obj");
    const auto bb = m.bounds();
    const Vec3 c = 0.5 * (bb.min + bb.max);
    for (auto& v : m.vertices) v -= c;
    const RadialDrop rd(m, 0.5, 360);
    std::mt19937 rng(3);
    std::uniform_real_distribution<double> ux(bb.min.x() - c.x(), bb.max.x() - c.x());
    for (int j : {0, 45, 123, 271}) {
        const DropCutter full(turned(m, rd.angleDeg(j)));
        const DropCutter culled = rd.at(j);
        EXPECT_LT(rd.triangleCount(j), m.faceCount() / 4);
        for (int i = 0; i < 30; ++i) {
            const double x = ux(rng);
            const double f = full.drop(ballCutter(1.0), x, 0.0, -1e9);
            if (f >= 0) {
                EXPECT_DOUBLE_EQ(culled.drop(ballCutter(1.0), x, 0.0, -1e9), f);
            }
        }
    }
}

TEST(LineDropCutter, AnswersAsTheGridBitForBitOnSyntheticShapes)
{
    const core::Mesh shapes[] = {boxAndCylinder(), cylinderX(8, -10, 10, 64), triangleSoup(5, 3000)};
    int compared = 0;
    for (const core::Mesh& m : shapes) {
        const RadialDrop rd(m, 1.5, 90);
        compared += compareLineWithGrid(rd, -12, 28, 7, 40, 11);
    }
    EXPECT_EQ(compared, 3 * 13 * 2 * 40 * 4 * 3);
    // Angle 0 puts the box's faces and the cylinder's seam exactly on y = 0 (ties at the
    // rim of the disc, vertices straight under the axis).
    const RadialDrop rd(boxAndCylinder(), 1.5, 8);
    compared = compareLineWithGrid(rd, -6, 26, 1, 60, 12);
    EXPECT_EQ(compared, 8 * 2 * 60 * 4 * 3);
}

TEST(LineDropCutter, AnswersAsTheGridAndTheWholeMeshOnKitten)
{
    FRESA_REQUIRE_SHARED_MESHES(dir);
    core::Mesh m = core::readMesh(dir / "kitten.obj");
    const auto bb = m.bounds();
    const Vec3 c = 0.5 * (bb.min + bb.max);
    for (auto& v : m.vertices) v -= c;
    const RadialDrop rd(m, 0.5, 360);
    const double xlo = bb.min.x() - c.x() - 1, xhi = bb.max.x() - c.x() + 1;
    EXPECT_EQ(compareLineWithGrid(rd, xlo, xhi, 37, 30, 21), 10 * 2 * 30 * 4 * 3);
    // And the whole mesh turned, where the contact lies above the axis (the tool's side).
    std::mt19937 rng(4);
    std::uniform_real_distribution<double> ux(xlo, xhi);
    for (int j : {0, 45, 123, 271}) {
        const DropCutter full(turned(m, rd.angleDeg(j)));
        LineDropCutter line = rd.lineAt(j);
        for (int i = 0; i < 40; ++i) {
            const double x = ux(rng);
            const double f = full.drop(ballCutter(1.0), x, 0.0, -1e9);
            if (f >= 0) {
                EXPECT_EQ(bits(line.drop(ballCutter(1.0), x, -1e9)), bits(f)) << "angle " << j << " x " << x;
            }
        }
    }
}

TEST(LineDropCutter, KnownHeightsAndCulls)
{
    // A cylinder of radius 8 along X: a ball of radius 0.5 over it touches at radius 8.
    const core::Mesh cyl = cylinderX(8, -10, 10, 256);
    const RadialDrop rd(cyl, 0.5, 64);
    LineDropCutter line = rd.lineAt(5);
    EXPECT_NEAR(line.drop(ballCutter(1.0), 0.0, -1e9), 8.0, 2e-3);  // 256 facets: sag < 1e-3
    EXPECT_DOUBLE_EQ(line.drop(ballCutter(1.0), 30.0, -3.0), -3.0);  // beyond the part: the floor
    // At most the triangles of the angle (its facets near the line, the end caps' fan
    // triangles about the axis).
    EXPECT_LE(line.triangleCount(), rd.triangleCount(5));
    EXPECT_GT(line.triangleCount(), 0u);
    // With query positions, the triangles far from them along X are left out.
    const std::vector<double> xs = {-2.0, 3.0};
    LineDropCutter few = rd.lineAt(5, xs);
    EXPECT_LT(few.triangleCount(), line.triangleCount());
    EXPECT_EQ(bits(few.drop(ballCutter(1.0), 3.0, -1e9)), bits(line.drop(ballCutter(1.0), 3.0, -1e9)));
}

TEST(LineDropCutter, BadInputIsRefused)
{
    const core::Mesh cyl = cylinderX(8, -10, 10, 32);
    const RadialDrop rd(cyl, 0.5, 64);
    LineDropCutter line = rd.lineAt(0);
    EXPECT_THROW(line.drop(ballCutter(1.5), 0.0, 0.0), core::UsageError);  // radius above the reach
    EXPECT_THROW(line.drop(ballCutter(1.0), std::nan(""), 0.0), core::UsageError);
    EXPECT_THROW(line.drop(Cutter{CutterShape::Ball, 1.0, 0.2}, 0.0, 0.0), core::UsageError);
    const std::vector<double> xs = {1.0, 2.0}, unsorted = {2.0, 1.0};
    LineDropCutter few = rd.lineAt(0, xs);
    EXPECT_THROW(few.drop(ballCutter(1.0), 1.5, 0.0), core::UsageError);  // not a position it was built for
    EXPECT_THROW(rd.lineAt(0, unsorted), core::UsageError);
    EXPECT_THROW(rd.lineAt(64), core::UsageError);
    EXPECT_THROW(rd.lineAt(-1), core::UsageError);
    const std::vector<TriangleCorners> one = {{Vec3(0, 0, 1), Vec3(1, 0, 1), Vec3(0, 1, 1)}};
    const std::vector<std::uint32_t> bad = {1};
    EXPECT_THROW(LineDropCutter(one, bad, 1.0, 0.0, 1.0), core::InputError);
    const std::vector<std::uint32_t> good = {0};
    EXPECT_THROW(LineDropCutter(one, good, 1.0, 0.0, 0.0), core::UsageError);
    LineDropCutter flat(one, good, 1.0, 0.0, 1.0);
    EXPECT_DOUBLE_EQ(flat.drop(flatCutter(1.0), 0.25, -1e9), 1.0);
    LineDropCutter empty(one, {}, 1.0, 0.0, 1.0);
    EXPECT_DOUBLE_EQ(empty.drop(flatCutter(1.0), 0.25, -4.0), -4.0);
}

TEST(RotaryFinishing, SpiralOnACylinderFollowsItsRadius)
{
    const core::Mesh cyl = cylinderX(10, -5, 45, 256);
    RotaryParams p;
    core::NullProgress np;
    const RotaryResult r = runRotaryFinishing(basicInput(cyl, 0, 40, 10), p, np);
    // X advances by at most the scallop stepover per turn.
    EXPECT_LE(r.stepover, scallopStepover(ballCutter(1.0), p.scallop) + 1e-12);
    EXPECT_EQ(r.turns, static_cast<int>(std::ceil(40 / scallopStepover(ballCutter(1.0), p.scallop) - 1e-9)));
    // The 256-gon's flats sit a little inside the circle: the tip rides between its
    // inradius and 10 mm.
    const double inradius = 10 * std::cos(std::numbers::pi / 256);
    EXPECT_GE(r.minTip, inradius - 1e-9);
    EXPECT_LE(r.maxTip, 10 + 1e-9);
    // The path: rapid in, ramp down, cuts with A turning one way and X rising, rapid out.
    ASSERT_GE(r.path.moves.size(), 4u);
    EXPECT_EQ(r.path.moves.front().kind, MoveKind::Rapid);
    EXPECT_EQ(r.path.moves[1].kind, MoveKind::Ramp);
    double lastA = 0, lastX = 0;
    for (std::size_t i = 2; i + 1 < r.path.moves.size(); ++i) {
        const auto& m = r.path.moves[i];
        ASSERT_EQ(m.kind, MoveKind::Cut);
        EXPECT_GT(m.a, lastA);
        EXPECT_LE(m.a - lastA, 10.0 + 1e-9); // moves stay short helices
        EXPECT_GE(m.to.x(), lastX);
        EXPECT_DOUBLE_EQ(m.to.y(), 0.0);
        lastA = m.a;
        lastX = m.to.x();
    }
    EXPECT_NEAR(lastA, 360.0 * r.turns, 1e-6);
    EXPECT_NEAR(lastX, 40.0, 1e-9);
    // Merging: far fewer moves than samples on a round part.
    EXPECT_LT(r.path.moves.size(), r.samples / 4);
}

TEST(RotaryFinishing, SquareBarFaceUpAndOnItsEdges)
{
    // A 16 mm square bar: a face up at A = 0 (tip at 8), an edge up at A = 45 (the ball on
    // the edge: tip at 8 sqrt(2) - 0 for a sharp edge, the ball touches the edge itself).
    const core::Mesh bar = test::boxMesh({-5, -8, -8}, {45, 8, 8});
    RotaryParams p;
    p.scallop = 0.2;
    core::NullProgress np;
    const RotaryResult r = runRotaryFinishing(basicInput(bar, 0, 40, 8 * std::sqrt(2.0)), p, np);
    EXPECT_NEAR(r.minTip, 8.0, 1e-9);
    // The samples fall within half an angle step (0.5 deg) of the edge: the edge then
    // stands 0.1 mm beside the ball's axis, which puts the tip about 0.01 mm lower.
    EXPECT_LE(r.maxTip, 8 * std::sqrt(2.0) + 1e-9);
    EXPECT_GT(r.maxTip, 8 * std::sqrt(2.0) - 0.02);
}

TEST(RotaryFinishing, ShankAndHolderStayOffTheMaterial)
{
    const core::Mesh target = cylinderX(10, -5, 45, 128);
    const core::Mesh rest = cylinderX(20, -5, 45, 128); // roughing left 10 mm all round
    RotaryInput in = basicInput(target, 0, 40, 20);
    in.rest = &rest;
    in.fluteLength = 3;
    in.shankDiameter = 3;
    core::NullProgress np;
    RotaryParams p;
    p.scallop = 0.2;
    RotaryResult r = runRotaryFinishing(in, p, np);
    // The shank above the 3 mm flutes may not enter the 20 mm rest: the tip stays at 17.
    const double restIn = 20 * std::cos(std::numbers::pi / 128);
    EXPECT_GE(r.minTip, restIn - 3 - 1e-6);
    EXPECT_LE(r.maxTip, 20 - 3 + 1e-6);
    // The holder 12 mm above the tip stays above the 20 mm rest: tip >= 8 (above the target
    // anyway); with a 25 mm stick-out it does not limit, with 5 mm it does: tip >= 15.
    in.rest = nullptr;
    in.holderDiameter = 19;
    in.stickout = 5;
    const core::Mesh tall = cylinderX(20, -5, 45, 128);
    in.target = &tall;
    r = runRotaryFinishing(in, p, np);
    EXPECT_GE(r.minTip, 20 - 5 - 1e-9); // the holder bound (the rest is the target here)
}

TEST(RotaryFinishing, BadInputIsRefused)
{
    const core::Mesh cyl = cylinderX(10, -5, 45);
    core::NullProgress np;
    RotaryInput in = basicInput(cyl, 10, 10, 10);
    EXPECT_THROW(runRotaryFinishing(in, {}, np), core::UsageError);
    in = basicInput(cyl, 0, 10, 10);
    in.clearanceZ = 5;
    EXPECT_THROW(runRotaryFinishing(in, {}, np), core::UsageError);
    RotaryParams p;
    p.sampleStep = 0;
    EXPECT_THROW(runRotaryFinishing(basicInput(cyl, 0, 10, 10), p, np), core::UsageError);
    EXPECT_THROW(RadialDrop(cyl, 0.0, 90), core::UsageError);
    EXPECT_THROW(RadialDrop(cyl, 1.0, 4), core::UsageError);
}

TEST(RotaryFinishing, PathLengthIsMeasuredOverThePart)
{
    // One turn at radius 10 with no X advance: the tip travels ~2 pi 10 over the part.
    Toolpath p;
    for (int k = 0; k <= 360; ++k) p.add(MoveKind::Cut, {5.0, 0.0, 10.0}, double(k));
    EXPECT_NEAR(p.length(MoveKind::Cut), 2 * std::numbers::pi * 10, 1e-3);
    // Without A the same points have no length.
    Toolpath q;
    for (int k = 0; k <= 360; ++k) q.add(MoveKind::Cut, {5.0, 0.0, 10.0});
    EXPECT_DOUBLE_EQ(q.length(MoveKind::Cut), 0.0);
}
