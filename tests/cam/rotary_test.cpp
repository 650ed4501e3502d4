// SPDX-License-Identifier: GPL-3.0-or-later
// Continuous rotary finishing (rotary.hpp): the per-angle culling changes no drop-cutter
// answer; the spiral follows known shapes, turns one way, advances X by the scallop
// stepover and keeps the shank and the holder off the material.
#include "fresa/cam/rotary.hpp"
#include "fresa/core/io.hpp"

#include "test_shapes.hpp"
#include "test_support.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>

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

} // namespace

TEST(RadialDrop, CullingChangesNoAnswer)
{
    // An off-centre box and a cylinder: triangles at every distance from the axis.
    core::Mesh m = test::boxMesh({-5, 3, -4}, {25, 12, 9});
    const core::Mesh c = cylinderX(6, 2, 20, 40);
    const auto base = static_cast<core::Index>(m.vertices.size());
    for (const auto& v : c.vertices) m.addVertex(v);
    for (std::size_t f = 0; f < c.faceCount(); ++f) {
        const auto idx = c.face(f);
        m.addTriangle(idx[0] + base, idx[1] + base, idx[2] + base);
    }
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
