// Tests of the tri-dexel stock: construction, flat/ball/bull sweeps, A rotation, meshing, deviation.
// SPDX-License-Identifier: GPL-3.0-or-later
#include "fresa/cam/dexel_stock.hpp"

#include "fresa/core/check.hpp"
#include "fresa/core/error.hpp"

#include "../support/test_shapes.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

namespace fresa::cam {
namespace {

constexpr double kPi = std::numbers::pi;

SimCutter flat(double d, double flutes = 10.0)
{
    SimCutter c;
    c.shape = CutterShape::Flat;
    c.diameter = d;
    c.fluteLength = flutes;
    c.shankDiameter = d;
    return c;
}

SimCutter ball(double d, double flutes = 10.0)
{
    SimCutter c = flat(d, flutes);
    c.shape = CutterShape::Ball;
    c.cornerRadius = d / 2;
    return c;
}

gcode::Vec4 at(double x, double y, double z, double a = 0.0) { return {x, y, z, a}; }

/// Box [0,40] x [-10,10] x [-10,10] as a dexel stock (top face z = 10).
DexelStock boxStock(double res)
{
    return DexelStock::fromMesh(test::boxMesh(core::Vec3(0, -10, -10), core::Vec3(40, 10, 10)), res);
}

/// Closed cylinder about +X from x0 to x1, radius r, `rings` rings of `segments` vertices
/// (so side vertices away from the caps have radial normals), outward quads and fans.
core::Mesh xCylinder(double r, double x0, double x1, int segments, int rings)
{
    core::Mesh m;
    for (int k = 0; k < rings; ++k)
        for (int i = 0; i < segments; ++i) {
            const double phi = 2 * kPi * i / segments;
            m.addVertex(core::Vec3(x0 + (x1 - x0) * k / (rings - 1), r * std::cos(phi), r * std::sin(phi)));
        }
    auto v = [&](int k, int i) { return static_cast<core::Index>(k * segments + (i % segments)); };
    // (k,i) -> (k,i+1) runs round +X, (k,i) -> (k+1,i) along it: tangent x axial = outward.
    for (int k = 0; k + 1 < rings; ++k)
        for (int i = 0; i < segments; ++i) m.addQuad(v(k, i), v(k, i + 1), v(k + 1, i + 1), v(k + 1, i));
    const core::Index c0 = m.addVertex(core::Vec3(x0, 0, 0)), c1 = m.addVertex(core::Vec3(x1, 0, 0));
    for (int i = 0; i < segments; ++i) {
        m.addTriangle(c0, v(0, i + 1), v(0, i));
        m.addTriangle(c1, v(rings - 1, i), v(rings - 1, i + 1));
    }
    return m;
}

TEST(DexelStock, CylinderVolumeAndMemory)
{
    const DexelStock s = DexelStock::cylinder(20, 30, 0.2);
    EXPECT_NEAR(s.volume(), kPi * 100 * 30, 0.005 * kPi * 100 * 30);
    EXPECT_TRUE(s.isMaterial(core::Vec3(15, 0, 0)));
    EXPECT_TRUE(s.isMaterial(core::Vec3(15, 9.7, 0)));
    EXPECT_FALSE(s.isMaterial(core::Vec3(15, 7.5, 7.5)));
    EXPECT_FALSE(s.isMaterial(core::Vec3(-0.3, 0, 0)));
    EXPECT_FALSE(s.isMaterial(core::Vec3(30.3, 0, 0)));
    // Mostly one interval per ray: the inline storage holds it, nothing on the heap.
    const auto n = s.gridSize();
    const std::size_t rays = std::size_t(n[1]) * n[2] + std::size_t(n[2]) * n[0] + std::size_t(n[0]) * n[1];
    EXPECT_LE(s.memoryBytes(), rays * 24 + 4096);
}

TEST(DexelStock, FromMeshBoxEqualsBoxVolume)
{
    const core::Mesh box = test::boxMesh(core::Vec3(1, 2, 3), core::Vec3(11, 9, 8));
    const DexelStock s = DexelStock::fromMesh(box, 0.25);
    EXPECT_NEAR(s.volume(), 350.0, 0.5);
    EXPECT_TRUE(s.isMaterial(core::Vec3(6, 5, 5)));
    EXPECT_FALSE(s.isMaterial(core::Vec3(6, 5, 8.2)));
    // Interval ends are exact along the rays.
    const auto iv = s.rayIntervals(2, 10, 10);
    ASSERT_EQ(iv.size(), 1u);
    EXPECT_FLOAT_EQ(iv[0].lo, 3.0f);
    EXPECT_FLOAT_EQ(iv[0].hi, 8.0f);
}

TEST(DexelStock, FromMeshCylinderMatchesAnalyticStock)
{
    const core::Mesh m = xCylinder(10, 0, 30, 256, 2);
    const DexelStock s = DexelStock::fromMesh(m, 0.2);
    const double polygon = 0.5 * 256 * 100 * std::sin(2 * kPi / 256) * 30;
    EXPECT_NEAR(s.volume(), polygon, 0.005 * polygon);
}

TEST(DexelStock, FlatSlotHasKnownVolumeAndSection)
{
    DexelStock s = boxStock(0.1);
    const double before = s.volume();
    // 4 mm flat, tip at z = 8: a slot 4 wide, 2 deep, 20 long between the end centres.
    const double removed = s.cut(flat(4), at(10, 0, 8), at(30, 0, 8));
    const double expected = 4 * 2 * 20 + kPi * 4 * 2;
    EXPECT_NEAR(removed, expected, 0.02 * expected);
    EXPECT_NEAR(before - s.volume(), removed, 1e-6 * before);
    EXPECT_FALSE(s.isMaterial(core::Vec3(20, 0, 9)));
    EXPECT_FALSE(s.isMaterial(core::Vec3(20, 1.7, 8.3)));
    EXPECT_TRUE(s.isMaterial(core::Vec3(20, 2.3, 9)));
    EXPECT_TRUE(s.isMaterial(core::Vec3(20, 0, 7.7)));
    EXPECT_FALSE(s.isMaterial(core::Vec3(31.7, 0, 9)));
    EXPECT_TRUE(s.isMaterial(core::Vec3(32.3, 0, 9)));
    // Cutting the same slot again removes nothing.
    EXPECT_NEAR(s.cut(flat(4), at(10, 0, 8), at(30, 0, 8)), 0.0, 1e-9);
}

TEST(DexelStock, ObliqueFlatMoveIsTheExactConvexSweep)
{
    // A ramp along X and Y: the sweep of a cylinder along a segment is convex, and the
    // floor under the move's middle lies on the tip's line.
    DexelStock s = boxStock(0.1);
    s.cut(flat(3), at(10, -5, 9), at(30, 5, 7));
    // Middle of the move: tip at (20, 0, 8).
    EXPECT_FALSE(s.isMaterial(core::Vec3(20, 0, 8.15)));
    EXPECT_TRUE(s.isMaterial(core::Vec3(20, 0, 7.85)));
    // Beside the path at 1.3 mm (inside the 1.5 mm radius) and at 1.8 mm.
    const core::Vec3 side = core::Vec3(-10, 20, 0).normalized();
    EXPECT_FALSE(s.isMaterial(core::Vec3(20, 0, 9.5) + 1.3 * side));
    EXPECT_TRUE(s.isMaterial(core::Vec3(20, 0, 9.5) + 1.8 * side));
}

TEST(DexelStock, BallSlotSectionIsASemicircle)
{
    DexelStock s = boxStock(0.1);
    // 4 mm ball, tip at z = 8: centre on the top face, section a half disc of radius 2.
    const double removed = s.cut(ball(4), at(10, 0, 8), at(30, 0, 8));
    const double expected = kPi * 4 / 2 * 20 + 2.0 / 3.0 * kPi * 8;
    EXPECT_NEAR(removed, expected, 0.02 * expected);
    for (int i = 0; i <= 12; ++i) {
        const double phi = kPi * (1 + i / 12.0);  // lower half circle
        const double y = std::cos(phi), z = 10 + std::sin(phi);
        EXPECT_FALSE(s.isMaterial(core::Vec3(20, 1.8 * y, 10 + 1.8 * (z - 10)))) << i;
        if (z < 9.9) {
            EXPECT_TRUE(s.isMaterial(core::Vec3(20, 2.2 * y, 10 + 2.2 * (z - 10)))) << i;
        }
    }
}

TEST(DexelStock, BullSectionHasRoundedCorners)
{
    DexelStock s = boxStock(0.1);
    SimCutter bull = flat(4);
    bull.shape = CutterShape::Bull;
    bull.cornerRadius = 1.0;
    const double removed = s.cut(bull, at(10, 0, 8), at(30, 0, 8));
    // Section: 4 x 2 minus two corner pieces of (1 - pi/4) mm^2.
    const double section = 8 - 2 * (1 - kPi / 4);
    EXPECT_GT(removed, section * 20);
    EXPECT_LT(removed, section * 20 + kPi * 4 * 2);
    EXPECT_TRUE(s.isMaterial(core::Vec3(20, 1.85, 8.1)));   // corner left by the torus
    EXPECT_FALSE(s.isMaterial(core::Vec3(20, 1.5, 8.5)));   // inside the torus
    EXPECT_FALSE(s.isMaterial(core::Vec3(20, 0.5, 8.1)));   // flat bottom
    EXPECT_FALSE(s.isMaterial(core::Vec3(20, 1.9, 9.5)));   // side wall
}

TEST(DexelStock, FullRotationCutsARing)
{
    DexelStock s = DexelStock::cylinder(30, 40, 0.2);
    // Flat 4 mm tool, tip at radius 10 above the axis, A from 0 to 360.
    const double removed = s.cut(flat(4, 8), at(20, 0, 10, 0), at(20, 0, 10, 360), 0.02);
    const double expected = kPi * (225 - 100) * 4;
    EXPECT_NEAR(removed, expected, 0.02 * expected);
    for (int k = 0; k < 16; ++k) {
        const double phi = 2 * kPi * k / 16;
        auto p = [&](double x, double rad) { return core::Vec3(x, rad * std::cos(phi), rad * std::sin(phi)); };
        EXPECT_FALSE(s.isMaterial(p(20, 12))) << k;
        EXPECT_FALSE(s.isMaterial(p(21.5, 14.5))) << k;
        EXPECT_TRUE(s.isMaterial(p(20, 9.6))) << k;
        EXPECT_TRUE(s.isMaterial(p(22.5, 12))) << k;
        EXPECT_TRUE(s.isMaterial(p(17.5, 12))) << k;
    }
}

TEST(DexelStock, HelixCutsAHelicalGroove)
{
    DexelStock s = DexelStock::cylinder(30, 60, 0.15);
    // 2 mm ball, tip at work z = 13 (1 mm below... centre at radius 14), X 10 -> 50 while
    // A turns twice: pitch 20 mm.
    s.cut(ball(2, 6), at(10, 0, 13, 0), at(50, 0, 13, 720));
    for (int i = 1; i < 20; ++i) {
        const double t = i / 20.0;
        const double x = 10 + 40 * t, a = 720 * t * kPi / 180;
        // The ball centre (x, 0, 14) in work coordinates is Rx(-A) of it in the stock frame.
        const core::Vec3 centre(x, 14 * std::sin(a), 14 * std::cos(a));
        EXPECT_FALSE(s.isMaterial(centre)) << i;
        EXPECT_FALSE(s.isMaterial(core::Vec3(x, 13.3 * std::sin(a), 13.3 * std::cos(a)))) << i;
        // Half a pitch further along X at the same angle: between the turns.
        if (x + 10 < 50) {
            EXPECT_TRUE(s.isMaterial(core::Vec3(x + 10, centre.y(), centre.z()))) << i;
        }
        // The other side of the axis at the same X.
        EXPECT_TRUE(s.isMaterial(core::Vec3(x, -centre.y(), -centre.z()))) << i;
    }
}

TEST(DexelStock, MeshOfCylinderIsClosedAndOriented)
{
    const DexelStock s = DexelStock::cylinder(20, 30, 0.25);
    core::NullProgress progress;
    const core::Mesh m = s.mesh(0.5, progress);
    core::CheckParams cp;
    cp.selfIntersections = false;
    const core::CheckReport rep = core::checkMesh(m, cp);
    EXPECT_EQ(rep.boundaryEdgeCount, 0u);
    EXPECT_EQ(rep.nonManifoldEdgeCount, 0u);
    EXPECT_EQ(rep.inconsistentEdgeCount, 0u);
    EXPECT_EQ(rep.components.size(), 1u);
    ASSERT_TRUE(rep.volume.has_value());
    EXPECT_NEAR(*rep.volume, kPi * 100 * 30, 0.02 * kPi * 100 * 30);
    EXPECT_NEAR(rep.bounds.max.x(), 30, 0.01);
    EXPECT_NEAR(rep.bounds.min.x(), 0, 0.01);
}

TEST(DexelStock, MeshAfterCutsStaysClosed)
{
    DexelStock s = DexelStock::cylinder(20, 30, 0.2);
    s.cut(ball(3), at(5, -12, 6), at(25, 12, 7));
    s.cut(flat(2, 7), at(15, 0, 4, 0), at(18, 0, 4, 270));
    core::NullProgress progress;
    const core::Mesh m = s.mesh(0.2, progress);
    core::CheckParams cp;
    cp.selfIntersections = false;
    const core::CheckReport rep = core::checkMesh(m, cp);
    EXPECT_EQ(rep.boundaryEdgeCount, 0u);
    EXPECT_EQ(rep.nonManifoldEdgeCount, 0u);
    EXPECT_EQ(rep.inconsistentEdgeCount, 0u);
    ASSERT_TRUE(rep.volume.has_value());
    EXPECT_NEAR(*rep.volume, s.volume(), 0.01 * s.volume());
}

TEST(DexelStock, SignedDeviationLeftoverAndGouge)
{
    DexelStock s = DexelStock::cylinder(60, 40, 0.2);
    const core::Mesh model = xCylinder(29.5, 5, 35, 120, 16);  // rings every 2 mm
    core::NullProgress progress;
    const auto dev = signedDeviation(s, model, 2.0, progress);
    ASSERT_EQ(dev.size(), model.vertexCount());
    for (int k = 1; k < 15; ++k)
        for (int i = 0; i < 120; ++i) EXPECT_NEAR(dev[k * 120 + i], 0.5, 0.02) << k << " " << i;
    // Cap centres: 5 mm of stock beyond each cap, clamped to the search distance.
    EXPECT_DOUBLE_EQ(dev[16 * 120], 2.0);
    EXPECT_DOUBLE_EQ(dev[16 * 120 + 1], 2.0);

    // Turn a 4 mm flat down to radius 29 at x = 20 (x in [18, 22]): the rings at x = 19
    // and 21 are gouged by 0.5 mm, the far rings keep +0.5.
    s.cut(flat(4, 5), at(20, 0, 29, 0), at(20, 0, 29, 360), 0.005);
    const auto dev2 = signedDeviation(s, model, 2.0, progress);
    for (int i = 0; i < 120; ++i) {
        EXPECT_NEAR(dev2[7 * 120 + i], -0.5, 0.03) << i;  // x = 19
        EXPECT_NEAR(dev2[8 * 120 + i], -0.5, 0.03) << i;  // x = 21
        EXPECT_NEAR(dev2[3 * 120 + i], 0.5, 0.02) << i;   // x = 11
    }
}

TEST(DexelStock, CollisionVolumeMeasuresTheShankWithoutCutting)
{
    DexelStock s = boxStock(0.1);
    SimCutter c = flat(4, 3);
    c.shankDiameter = 6;
    const double before = s.volume();
    // Tip at z = 5: flutes up to 8, shank from 8 up: 2 mm of it inside the box (top z = 10).
    const double v = s.collisionVolume(c, 20, at(10, 0, 5), at(20, 0, 5));
    const double expected = (6 * 10 + kPi * 9) * 2;
    EXPECT_NEAR(v, expected, 0.03 * expected);
    EXPECT_EQ(s.volume(), before);
    EXPECT_EQ(s.collisionVolume(c, 20, at(10, 0, 8), at(20, 0, 8)), 0.0);
    // Once the flutes have cleared a pocket under it, the shank is free.
    s.cut(flat(6.5, 10), at(5, 0, 4), at(25, 0, 4));
    EXPECT_NEAR(s.collisionVolume(c, 20, at(10, 0, 5), at(20, 0, 5)), 0.0, 1e-9);
}

TEST(DexelStock, DeterministicAcrossRuns)
{
    auto run = [] {
        DexelStock s = DexelStock::cylinder(30, 40, 0.2);
        double total = 0;
        total += s.cut(flat(6, 8), at(0, -20, 12), at(40, 20, 8));  // many rays: parallel rows
        total += s.cut(ball(2), at(5, 3, 11, 10), at(30, -2, 10, 200));
        SimCutter bull = flat(3);
        bull.shape = CutterShape::Bull;
        bull.cornerRadius = 0.5;
        total += s.cut(bull, at(35, 0, 12, 0), at(35, 0, 12, 90));
        return std::make_pair(total, s);
    };
    const auto [t1, s1] = run();
    const auto [t2, s2] = run();
    EXPECT_EQ(t1, t2);
    EXPECT_EQ(s1.volume(), s2.volume());
    const auto n = s1.gridSize();
    for (int i2 = 0; i2 < n[2]; i2 += 7)
        for (int i1 = 0; i1 < n[1]; i1 += 7) {
            const auto a = s1.rayIntervals(0, i1, i2), b = s2.rayIntervals(0, i1, i2);
            ASSERT_EQ(a.size(), b.size());
            for (std::size_t k = 0; k < a.size(); ++k) {
                EXPECT_EQ(a[k].lo, b[k].lo);
                EXPECT_EQ(a[k].hi, b[k].hi);
            }
        }
}

TEST(DexelStock, RetracingAFlatPassTakesNothingAndChangesNoRay)
{
    // A flat end's floor is stored rounded to float; a later pass over the same floor
    // (the next move of a contour, a retrace) must leave every ray as it is, while a pass
    // 2 um deeper must still take its layer. At A = 0 the tool axis runs along a grid
    // (the along-axis sweep), at A = 36 deg across all of them (the general level move).
    for (const double a : {0.0, 36.0}) {
        DexelStock s = DexelStock::cylinder(30, 40, 0.1);
        const SimCutter c = flat(3, 8);
        EXPECT_GT(s.cut(c, at(5, -4, 12, a), at(30, 3, 12, a)), 10.0);
        DexelStock once = s;
        EXPECT_EQ(s.cut(c, at(8, -3.16, 12, a), at(25, 1.6, 12, a)), 0.0) << "A = " << a;
        EXPECT_EQ(s.cut(c, at(30, 3, 12, a), at(5, -4, 12, a)), 0.0) << "A = " << a;
        const auto n = s.gridSize();
        for (int d = 0; d < 3; ++d) {
            const int n1 = n[(d + 1) % 3], n2 = n[(d + 2) % 3];
            for (int i2 = 0; i2 < n2; i2 += 3)
                for (int i1 = 0; i1 < n1; i1 += 3) {
                    const auto x = s.rayIntervals(d, i1, i2), y = once.rayIntervals(d, i1, i2);
                    ASSERT_EQ(x.size(), y.size()) << "A = " << a << ", grid " << d;
                    for (std::size_t k = 0; k < x.size(); ++k) {
                        ASSERT_EQ(x[k].lo, y[k].lo);
                        ASSERT_EQ(x[k].hi, y[k].hi);
                    }
                }
        }
        // 2 um deeper: the floor's area (25.96 mm x 3 mm plus the end caps) x 0.002 mm. A
        // tri-dexel volume is the mean of the three grids' lengths: the grids whose rays
        // lie in the floor's plane (X and Y at A = 0) see a layer thinner than their
        // spacing only where a ray falls into it, so at least the third of the grid across
        // the floor counts.
        const double floorArea = 25.96 * 3;
        const double deeper = s.cut(c, at(5, -4, 11.998, a), at(30, 3, 11.998, a));
        EXPECT_GT(deeper, 0.9 * 0.002 * floorArea / 3) << "A = " << a;
        EXPECT_LT(deeper, 1.5 * 0.002 * (floorArea + 7.07)) << "A = " << a;
    }
}

TEST(DexelStock, FixedFrameCutFacesAnEnd)
{
    // An end setup (job.hpp): work X Y Z = stock y, z, x - 30, tool along stock +X.
    DexelStock s = DexelStock::cylinder(20, 30, 0.1);
    Eigen::Matrix3d rot;
    rot << 0, 1, 0, 0, 0, 1, 1, 0, 0;
    const core::Vec3 off(0, 0, -30);
    const double before = s.volume();
    // A 4 mm flat 1 mm below the end face along work X: a band |z| <= 2 of the end disc.
    const double removed = s.cut(flat(4), core::Vec3(-12, 0, -1), core::Vec3(12, 0, -1), rot, off);
    const double expected = 2 * (2 * std::sqrt(96.0) + 100 * std::asin(0.2));  // int_-2^2 2 sqrt(100 - z^2) dz
    EXPECT_NEAR(removed, expected, 0.01 * expected);
    EXPECT_NEAR(before - s.volume(), expected, 0.01 * expected);
    EXPECT_FALSE(s.isMaterial(core::Vec3(29.5, 0, 0)));
    EXPECT_FALSE(s.isMaterial(core::Vec3(29.5, 5, 1.5)));
    EXPECT_TRUE(s.isMaterial(core::Vec3(29.5, 0, 2.6)));
    EXPECT_TRUE(s.isMaterial(core::Vec3(28.7, 0, 0)));
    // The faced bottom is exact along the X rays: it ends at x = 29.
    const auto n = s.gridSize();
    const auto iv = s.rayIntervals(0, n[1] / 2, n[2] / 2);
    ASSERT_EQ(iv.size(), 1u);
    EXPECT_NEAR(iv[0].hi, 29.0, 1e-5);

    // The shank (6 mm) above 0.5 mm flutes, at the band's end: half a millimetre of the
    // untouched end face under its disc outside the band.
    SimCutter c = flat(4, 0.5);
    c.shankDiameter = 6;
    const double v = s.collisionVolume(c, 10, core::Vec3(0, 6, -1), core::Vec3(0, 6, -1), rot, off);
    EXPECT_NEAR(v, kPi * 9 * 0.5, 0.05 * kPi * 9 * 0.5);
    // Above the end face nothing is met, and no ray is visited for it.
    EXPECT_EQ(s.cut(flat(4), core::Vec3(-12, 0, 0.5), core::Vec3(12, 6, 0.5), rot, off), 0.0);
    Eigen::Matrix3d bad = rot;
    bad(0, 0) = 0.5;
    EXPECT_THROW(s.cut(flat(4), core::Vec3(0, 0, 0), core::Vec3(1, 0, 0), bad, off), core::UsageError);
    EXPECT_THROW(s.collisionVolume(c, 1, core::Vec3(0, 0, 0), core::Vec3(1, 0, 0), rot, off, -1.0), core::UsageError);
}

TEST(DexelStock, SampledCollisionVolumeApproximatesTheFullOne)
{
    DexelStock s = boxStock(0.05);
    SimCutter c = flat(4, 3);
    c.shankDiameter = 6;
    const double full = s.collisionVolume(c, 20, at(10, 0, 5), at(20, 0, 5));
    const double sampled = s.collisionVolume(c, 20, at(10, 0, 5), at(20, 0, 5), 0.2);
    EXPECT_NEAR(sampled, full, 0.05 * full);
    EXPECT_NE(sampled, full);  // every 4th ray only
}

TEST(DexelStock, BadParametersThrow)
{
    EXPECT_THROW(DexelStock::cylinder(-1, 10, 0.1), core::UsageError);
    EXPECT_THROW(DexelStock::cylinder(10, 10, 0), core::UsageError);
    EXPECT_THROW(DexelStock::cylinder(10, 10, 20), core::UsageError);
    DexelStock s = DexelStock::cylinder(10, 10, 0.5);
    EXPECT_THROW(s.cut(flat(0), at(0, 0, 0), at(1, 0, 0)), core::UsageError);
    EXPECT_THROW(s.cut(flat(2), at(0, 0, 0), at(1, 0, 0), 0.0), core::UsageError);
    EXPECT_THROW(s.cut(ball(2, 0.5), at(0, 0, 0), at(1, 0, 0)), core::UsageError);
    SimCutter bull = flat(2);
    bull.shape = CutterShape::Bull;
    bull.cornerRadius = 1.5;
    EXPECT_THROW(s.cut(bull, at(0, 0, 0), at(1, 0, 0)), core::UsageError);
    EXPECT_THROW(s.cut(flat(2), at(0, 0, 0), at(NAN, 0, 0)), core::UsageError);
    EXPECT_THROW(s.collisionVolume(flat(2), 0.0, at(0, 0, 0), at(1, 0, 0)), core::UsageError);
    core::NullProgress progress;
    EXPECT_THROW(s.mesh(0.2, progress), core::UsageError);
    EXPECT_THROW(signedDeviation(s, test::boxMesh(core::Vec3(0, 0, 0), core::Vec3(1, 1, 1)), 0.0, progress),
                 core::UsageError);
    core::Mesh open = test::boxMesh(core::Vec3(0, 0, 0), core::Vec3(1, 1, 1));
    open.faceStart.pop_back();
    open.faceIndices.resize(open.faceStart.back());
    EXPECT_THROW(DexelStock::fromMesh(open, 0.1), core::InputError);
}

TEST(DexelStock, MeshIsCancellable)
{
    const DexelStock s = DexelStock::cylinder(10, 10, 0.5);
    core::NullProgress progress;
    progress.requestCancel();
    EXPECT_THROW(s.mesh(0.5, progress), core::Cancelled);
}

} // namespace
} // namespace fresa::cam
