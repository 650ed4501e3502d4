// Tests of the exact drop-cutter (flat, ball, bull) and the scallop stepover.
// SPDX-License-Identifier: GPL-3.0-or-later
#include "fresa/cam/drop_cutter.hpp"

#include "fresa/core/error.hpp"
#include "fresa/core/io.hpp"

#include "test_shapes.hpp"
#include "test_support.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <random>

using namespace fresa;
using cam::Cutter;
using cam::DropCutter;

namespace {

constexpr double kNegInf = -std::numeric_limits<double>::infinity();

std::vector<Cutter> allCutters(double diameter)
{
    return {cam::flatCutter(diameter), cam::ballCutter(diameter), cam::bullCutter(diameter, 0.3 * diameter)};
}

/// f(rho) of the header, written independently: lower surface height above the tip.
double profile(const Cutter& c, double rho)
{
    const double R = 0.5 * c.diameter;
    switch (c.shape) {
    case cam::CutterShape::Flat: return 0.0;
    case cam::CutterShape::Ball: return R - std::sqrt(R * R - rho * rho);
    case cam::CutterShape::Bull: {
        const double r = c.cornerRadius, a = R - r;
        return rho <= a ? 0.0 : r - std::sqrt(r * r - (rho - a) * (rho - a));
    }
    }
    return 0.0;
}

/// Contact height of the cutter at (x, y) against a single point: p.z - f(rho), or -inf.
double pointContact(const Cutter& c, double x, double y, const core::Vec3& p)
{
    const double rho = std::hypot(p.x() - x, p.y() - y);
    if (rho > 0.5 * c.diameter) return kNegInf;
    return p.z() - profile(c, rho);
}

/// A square [-L, L]^2 at height z, split into n x n quads (triangulated by the fan).
core::Mesh plane(double L, double z, int n, double slopeX = 0.0)
{
    core::Mesh m;
    for (int j = 0; j <= n; ++j)
        for (int i = 0; i <= n; ++i) {
            const double x = -L + 2 * L * i / n, y = -L + 2 * L * j / n;
            m.addVertex(core::Vec3(x, y, z + slopeX * x));
        }
    for (int j = 0; j < n; ++j)
        for (int i = 0; i < n; ++i) {
            const core::Index a = static_cast<core::Index>(j * (n + 1) + i);
            m.addQuad(a, a + 1, a + 1 + static_cast<core::Index>(n + 1), a + static_cast<core::Index>(n + 1));
        }
    return m;
}

/// UV sphere of radius rs centred at the origin, vertices on the sphere.
core::Mesh uvSphere(double rs, int nu, int nv)
{
    core::Mesh m;
    m.addVertex(core::Vec3(0, 0, rs));
    for (int j = 1; j < nv; ++j) {
        const double th = std::numbers::pi * j / nv;
        for (int i = 0; i < nu; ++i) {
            const double ph = 2 * std::numbers::pi * i / nu;
            m.addVertex(rs * core::Vec3(std::sin(th) * std::cos(ph), std::sin(th) * std::sin(ph), std::cos(th)));
        }
    }
    const core::Index south = m.addVertex(core::Vec3(0, 0, -rs));
    auto v = [&](int j, int i) { return static_cast<core::Index>(1 + (j - 1) * nu + (i % nu)); };
    for (int i = 0; i < nu; ++i) m.addTriangle(0, v(1, i), v(1, i + 1));
    for (int j = 1; j + 1 < nv; ++j)
        for (int i = 0; i < nu; ++i) {
            m.addTriangle(v(j, i), v(j + 1, i), v(j + 1, i + 1));
            m.addTriangle(v(j, i), v(j + 1, i + 1), v(j, i + 1));
        }
    for (int i = 0; i < nu; ++i) m.addTriangle(south, v(nv - 1, i + 1), v(nv - 1, i));
    return m;
}

/// Exact tip height of a cutter on a sphere of radius rs centred at the origin, axis at
/// XY distance rho (cutter meeting the upper hemisphere near its top).
double sphereTip(const Cutter& c, double rs, double rho)
{
    const double R = 0.5 * c.diameter;
    const double r = c.shape == cam::CutterShape::Flat ? 0.0 : c.cornerRadius;
    const double a = R - r;
    // The cutter's flat disc (radius a) covers the top, else its corner circle (centre on
    // the ring of radius a, r above the tip) rides the offset sphere of radius rs + r.
    if (rho <= a) return rs;
    const double xc = rho - a;
    return std::sqrt((rs + r) * (rs + r) - xc * xc) - r;
}

} // namespace

TEST(DropCutter, CutterValidation)
{
    EXPECT_NO_THROW(cam::validateCutter(Cutter{}));
    EXPECT_NO_THROW(cam::validateCutter(cam::bullCutter(3, 0.5)));
    EXPECT_THROW(cam::validateCutter(cam::ballCutter(0)), core::UsageError);
    EXPECT_THROW(cam::validateCutter(cam::ballCutter(std::nan(""))), core::UsageError);
    EXPECT_THROW(cam::validateCutter(cam::bullCutter(3, 1.5)), core::UsageError);
    EXPECT_THROW(cam::validateCutter(cam::bullCutter(3, 0)), core::UsageError);
    EXPECT_THROW(cam::validateCutter(Cutter{cam::CutterShape::Flat, 3, 0.5}), core::UsageError);
    EXPECT_THROW(cam::validateCutter(Cutter{cam::CutterShape::Ball, 3, 1.0}), core::UsageError);
    const DropCutter dc(plane(5, 0, 1));
    EXPECT_THROW(dc.drop(cam::ballCutter(-1), 0, 0, 0), core::UsageError);
}

TEST(DropCutter, RejectsNonFiniteMesh)
{
    core::Mesh m = plane(1, 0, 1);
    m.vertices[2].z() = std::numeric_limits<double>::quiet_NaN();
    EXPECT_THROW(DropCutter{m}, core::InputError);
}

TEST(DropCutter, HorizontalPlaneGivesItsHeight)
{
    const double h = 3.25;
    const DropCutter dc(plane(10, h, 7));
    EXPECT_EQ(dc.triangleCount(), 2u * 49u);
    std::mt19937 rng(1);
    std::uniform_real_distribution<double> u(-8, 8);
    for (const Cutter& c : allCutters(3.0))
        for (int k = 0; k < 200; ++k) EXPECT_NEAR(dc.drop(c, u(rng), u(rng), -100), h, 1e-12);
}

TEST(DropCutter, TiltedPlaneClosedForms)
{
    // z = m x: ball tip = z(c) + R (sqrt(1 + m^2) - 1); flat: z(c) + R |m|;
    // bull: z(c) + a |m| + r (sqrt(1 + m^2) - 1)  (a = R - r, the ring's uphill point).
    const double m = 0.7, R = 1.5, r = 0.45, a = R - r;
    const DropCutter dc(plane(10, 1.0, 5, m));
    for (double x : {-3.3, 0.1, 2.9})
        for (double y : {-4.0, 0.0, 5.5}) {
            const double z = 1.0 + m * x;
            EXPECT_NEAR(dc.drop(cam::ballCutter(2 * R), x, y, -100), z + R * (std::sqrt(1 + m * m) - 1), 1e-12);
            EXPECT_NEAR(dc.drop(cam::flatCutter(2 * R), x, y, -100), z + R * m, 1e-12);
            EXPECT_NEAR(dc.drop(cam::bullCutter(2 * R, r), x, y, -100), z + a * m + r * (std::sqrt(1 + m * m) - 1),
                        1e-12);
        }
}

TEST(DropCutter, HorizontalEdgeClosedForms)
{
    // A steep triangle whose top edge runs along the X axis at height H; the axis at
    // XY distance d > 0 on the open side touches the edge: ball H - R + sqrt(R^2 - d^2),
    // flat H, bull H (d <= a) or H - r + sqrt(r^2 - (d - a)^2).
    const double H = 2.0, R = 1.5, r = 0.5, a = R - r;
    core::Mesh m;
    m.addVertex(core::Vec3(-10, 0, H));
    m.addVertex(core::Vec3(10, 0, H));
    m.addVertex(core::Vec3(0, -0.05, H - 50));
    m.addTriangle(0, 1, 2);
    const DropCutter dc(m);
    for (double d : {0.0, 0.3, 0.9, 1.2, 1.45}) {
        EXPECT_NEAR(dc.drop(cam::ballCutter(2 * R), 1.0, d, -100), H - R + std::sqrt(R * R - d * d), 1e-12) << d;
        EXPECT_NEAR(dc.drop(cam::flatCutter(2 * R), 1.0, d, -100), H, 1e-12) << d;
        const double bull = d <= a ? H : H - r + std::sqrt(r * r - (d - a) * (d - a));
        EXPECT_NEAR(dc.drop(cam::bullCutter(2 * R, r), 1.0, d, -100), bull, 1e-12) << d;
    }
    EXPECT_EQ(dc.drop(cam::ballCutter(2 * R), 1.0, 1.6, -7.0), -7.0);  // out of reach: the floor
}

TEST(DropCutter, ApexVertexClosedForms)
{
    // A needle-like tetrahedron: apex (0, 0, H), base 100 mm lower and 1 mm wide, so only the
    // apex is touched for d <= 0.9 R: ball H - R + sqrt(R^2 - d^2); flat H; bull (torus vs
    // point) H when d <= a, else H - r + sqrt(r^2 - (d - a)^2).
    const double H = 5.0, R = 1.0, r = 0.4, a = R - r;
    core::Mesh m;
    m.addVertex(core::Vec3(0, 0, H));
    for (int k = 0; k < 3; ++k) {
        const double ph = 2 * std::numbers::pi * k / 3;
        m.addVertex(core::Vec3(0.5 * std::cos(ph), 0.5 * std::sin(ph), H - 100));
    }
    m.addTriangle(0, 1, 2), m.addTriangle(0, 2, 3), m.addTriangle(0, 3, 1), m.addTriangle(1, 3, 2);
    const DropCutter dc(m);
    for (double d : {0.0, 0.2, 0.55, 0.7, 0.9}) {
        const double x = d * std::cos(0.3), y = d * std::sin(0.3);
        EXPECT_NEAR(dc.drop(cam::ballCutter(2 * R), x, y, -1e3), H - R + std::sqrt(R * R - d * d), 1e-12) << d;
        EXPECT_NEAR(dc.drop(cam::flatCutter(2 * R), x, y, -1e3), H, 1e-12) << d;
        const double bull = d <= a ? H : H - r + std::sqrt(r * r - (d - a) * (d - a));
        EXPECT_NEAR(dc.drop(cam::bullCutter(2 * R, r), x, y, -1e3), bull, 1e-12) << d;
    }
}

TEST(DropCutter, SlopedEdgeMatchesDenseSampling)
{
    // A lone segment (a zero-area triangle: no facet) in general position. The exact edge
    // contact is the maximum of the point contact along it; 200001 samples bound it from
    // below. The flat's maximum is where the edge leaves the disc (g linear, slope ez per
    // unit t), so its sampling error is <= |ez| / n; the ball's and bull's maximum is
    // interior (their profile is vertical at the rim) or a sampled end, error ~ g'' dt^2.
    const core::Vec3 p(-1.2, -0.4, 0.3), q(1.4, 0.9, 1.9);
    core::Mesh m;
    m.addVertex(p), m.addVertex(q), m.addVertex(0.5 * (p + q));
    m.addTriangle(0, 1, 2);
    const DropCutter dc(m);
    std::mt19937 rng(7);
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    for (const Cutter& c : allCutters(2.4))
        for (int k = 0; k < 20; ++k) {
            const double x = u(rng), y = u(rng);
            double sampled = kNegInf;
            const int n = 200000;
            for (int i = 0; i <= n; ++i) sampled = std::max(sampled, pointContact(c, x, y, p + (q - p) * i / n));
            const double got = dc.drop(c, x, y, kNegInf);
            if (sampled == kNegInf) {
                EXPECT_EQ(got, kNegInf);
                continue;
            }
            EXPECT_GE(got, sampled - 1e-12);
            const double tol = c.shape == cam::CutterShape::Flat ? std::abs(q.z() - p.z()) / n : 1e-9;
            EXPECT_LE(got, sampled + tol) << int(c.shape) << " " << k;
        }
}

TEST(DropCutter, TessellatedSphere)
{
    // The mesh's vertices lie on the sphere of radius rs and its faces are at least
    // `inner` from the centre (measured below), so the mesh lies between the spheres of
    // radius inner and rs, and every drop lies between the exact answers for those two
    // spheres (the drop is monotone in the solid). 400 x 200 segments: rs - inner ~ 1.2e-3 mm.
    const double rs = 20.0;
    const core::Mesh m = uvSphere(rs, 400, 200);
    double inner = rs;
    for (const auto& t : m.triangles()) {
        const core::Vec3 a = m.vertices[t[0]], b = m.vertices[t[1]], c = m.vertices[t[2]];
        const core::Vec3 n = (b - a).cross(c - a).normalized();
        inner = std::min(inner, std::abs(n.dot(a)));
    }
    ASSERT_LT(rs - inner, 2e-3);
    const DropCutter dc(m);
    std::mt19937 rng(3);
    std::uniform_real_distribution<double> u(-12, 12);
    for (const Cutter& c : allCutters(3.0))
        for (int k = 0; k < 200; ++k) {
            const double x = u(rng), y = u(rng), rho = std::hypot(x, y);
            const double got = dc.drop(c, x, y, -100);
            EXPECT_LE(got, sphereTip(c, rs, rho) + 1e-9);
            EXPECT_GE(got, sphereTip(c, inner, rho) - 1e-9);
        }
}

TEST(DropCutter, FloorAndEmptyMesh)
{
    const DropCutter empty{core::Mesh{}};
    EXPECT_EQ(empty.triangleCount(), 0u);
    EXPECT_EQ(empty.drop(Cutter{}, 0, 0, -3.5), -3.5);
    const DropCutter dc(plane(5, 1.0, 2));
    EXPECT_EQ(dc.drop(cam::ballCutter(2), 20, 0, -2.0), -2.0);  // off the mesh
    EXPECT_EQ(dc.drop(cam::ballCutter(2), 0, 0, 4.0), 4.0);     // floor above the contact
    EXPECT_NEAR(dc.drop(cam::ballCutter(2), 0, 0, -4.0), 1.0, 1e-12);
    EXPECT_NEAR(dc.drop(cam::ballCutter(2), 5.5, 0, -4.0), 1.0 - 1.0 + std::sqrt(1 - 0.25), 1e-12);  // rim edge
}

TEST(DropCutter, BatchAndGridEqualSerial)
{
    const DropCutter dc(uvSphere(10, 60, 30));
    const Cutter c = cam::bullCutter(2.0, 0.4);
    std::vector<Eigen::Vector2d> xy;
    for (int j = 0; j < 40; ++j)
        for (int i = 0; i < 50; ++i) xy.emplace_back(-12 + 0.5 * i, -10 + 0.5 * j);
    std::vector<double> out(xy.size());
    core::NullProgress progress;
    dc.drop(c, xy, -1.0, out, &progress);
    const auto grid = dc.dropGrid(c, -12, -10, 0.5, 50, 40, -1.0);
    for (std::size_t k = 0; k < xy.size(); ++k) {
        EXPECT_EQ(out[k], dc.drop(c, xy[k].x(), xy[k].y(), -1.0));
        EXPECT_EQ(grid[k], out[k]);
    }
    std::vector<double> tooShort(3);
    EXPECT_THROW(dc.drop(c, xy, 0.0, tooShort), core::InputError);
    EXPECT_THROW(dc.dropGrid(c, 0, 0, 0.0, 2, 2, 0.0), core::UsageError);
    EXPECT_THROW(dc.dropGrid(c, 0, 0, 1.0, 0, 2, 0.0), core::UsageError);
    core::NullProgress cancelled;
    cancelled.requestCancel();
    EXPECT_THROW(dc.drop(c, xy, 0.0, out, &cancelled), core::Cancelled);
}

TEST(DropCutter, KittenIndexedEqualsBruteForceAndDoesNotGouge)
{
    FRESA_REQUIRE_SHARED_MESHES(dir);
    const core::Mesh mesh = core::readMesh(dir / "kitten.obj");
    const DropCutter dc(mesh);
    const core::BoundingBox& bb = dc.bounds();
    std::mt19937 rng(11);
    std::uniform_real_distribution<double> ux(bb.min.x() - 1, bb.max.x() + 1), uy(bb.min.y() - 1, bb.max.y() + 1);
    const double scale = bb.diagonal();
    const auto tris = mesh.triangles();
    std::uniform_int_distribution<std::size_t> pick(0, tris.size() - 1);
    std::uniform_real_distribution<double> unit(0, 1);
    for (const Cutter& c : allCutters(0.05 * scale)) {
        const double R = 0.5 * c.diameter;
        std::vector<double> fast;
        for (int k = 0; k < 2000; ++k) {
            const double x = ux(rng), y = uy(rng);
            const double got = dc.drop(c, x, y, -1e9);
            fast.push_back(got);
            EXPECT_NEAR(got, dc.dropBruteForce(c, x, y, -1e9), 1e-9) << int(c.shape) << " at " << x << ", " << y;
        }
        // Every cutter at its returned height clears random surface points near its axis:
        // the no-gouge invariant, with a tolerance of rounding.
        for (int k = 0; k < 300; ++k) {
            const auto& t = tris[pick(rng)];
            double b0 = unit(rng), b1 = unit(rng);
            if (b0 + b1 > 1) b0 = 1 - b0, b1 = 1 - b1;
            const core::Vec3 s = mesh.vertices[t[0]] + b0 * (mesh.vertices[t[1]] - mesh.vertices[t[0]]) +
                                 b1 * (mesh.vertices[t[2]] - mesh.vertices[t[0]]);
            const double x = s.x() + R * (unit(rng) - 0.5), y = s.y() + R * (unit(rng) - 0.5);
            EXPECT_LE(pointContact(c, x, y, s), dc.drop(c, x, y, kNegInf) + 1e-9 * scale);
        }
    }
    // Same diameter: flat >= bull >= ball (their profiles are nested, f_flat <= f_bull <= f_ball),
    // and a larger ball sits at least as high as a smaller one (f decreases with R).
    for (int k = 0; k < 300; ++k) {
        const double x = ux(rng), y = uy(rng), D = 0.04 * scale;
        const double flat = dc.drop(cam::flatCutter(D), x, y, -1e9);
        const double bull = dc.drop(cam::bullCutter(D, 0.25 * D), x, y, -1e9);
        const double ball = dc.drop(cam::ballCutter(D), x, y, -1e9);
        EXPECT_GE(flat, bull - 1e-12 * scale);
        EXPECT_GE(bull, ball - 1e-12 * scale);
        EXPECT_GE(dc.drop(cam::ballCutter(1.5 * D), x, y, -1e9), ball - 1e-12 * scale);
    }
}

// --- scallop stepover ---------------------------------------------------------------

TEST(ScallopStepover, FlatSurfaceFormulas)
{
    const double h = 0.02;
    EXPECT_NEAR(cam::scallopStepover(cam::ballCutter(1.0), h), 2 * std::sqrt(2 * 0.5 * h - h * h), 1e-15);
    EXPECT_NEAR(cam::scallopStepover(cam::bullCutter(3.0, 0.5), h), 2.0 + 2 * std::sqrt(2 * 0.5 * h - h * h), 1e-15);
    EXPECT_EQ(cam::scallopStepover(cam::flatCutter(3.0), h), 3.0);
    EXPECT_EQ(cam::scallopStepover(cam::ballCutter(1.0), 0.7), 1.0);  // beyond R: the full diameter
    EXPECT_THROW(cam::scallopStepover(cam::ballCutter(1.0), 0.0), core::UsageError);
    EXPECT_THROW(cam::scallopStepover(cam::ballCutter(1.0), -1.0), core::UsageError);
    EXPECT_THROW(cam::scallopStepover(cam::ballCutter(1.0), 0.01, 0.0), core::UsageError);
    EXPECT_THROW(cam::scallopStepover(cam::ballCutter(1.0), 0.01, -0.4), core::UsageError);  // concave tighter than R
    // A large radius converges to the flat-surface answer.
    EXPECT_NEAR(cam::scallopStepover(cam::ballCutter(1.0), h, 1e7), cam::scallopStepover(cam::ballCutter(1.0), h),
                1e-7);
    EXPECT_NEAR(cam::scallopStepover(cam::ballCutter(1.0), h, -1e7), cam::scallopStepover(cam::ballCutter(1.0), h),
                1e-7);
}

namespace {

/// The intersection points of two circles (centres c1, c2, radius r) in the plane.
std::pair<Eigen::Vector2d, Eigen::Vector2d> circleCircle(const Eigen::Vector2d& c1, const Eigen::Vector2d& c2, double r)
{
    const Eigen::Vector2d mid = 0.5 * (c1 + c2), d = c2 - c1;
    const double half = 0.5 * d.norm();
    const double k = std::sqrt(r * r - half * half);
    const Eigen::Vector2d perp = Eigen::Vector2d(-d.y(), d.x()).normalized();
    return {mid + k * perp, mid - k * perp};
}

} // namespace

TEST(ScallopStepover, BallCuspOnCurvedSurfacesIsTheScallop)
{
    // Place two ball centres at the returned stepover on the offset circle (radius Rs + R
    // convex, S - R concave, symmetric about the top/bottom), intersect the two cutter
    // circles and measure the material-side cusp's distance to the surface circle.
    for (double R : {0.5, 1.5})
        for (double Rs : {3.0, 10.0, 80.0, -4.0, -25.0})
            for (double h : {0.002, 0.02, 0.1}) {
                const double s = cam::scallopStepover(cam::ballCutter(2 * R), h, Rs);
                ASSERT_GT(s, 0.0);
                ASSERT_LE(s, 2 * R);
                const Eigen::Vector2d O(0, 0);
                const double rc = Rs > 0 ? Rs + R : -Rs - R;
                const double side = Rs > 0 ? 1.0 : -1.0;  // convex: centres above O; concave: below
                const double yc = side * std::sqrt(rc * rc - 0.25 * s * s);
                const auto [p1, p2] = circleCircle(Eigen::Vector2d(-0.5 * s, yc), Eigen::Vector2d(0.5 * s, yc), R);
                // The material side: toward O for convex (material inside), away for concave.
                const double d1 = (p1 - O).norm(), d2 = (p2 - O).norm();
                const double cusp = Rs > 0 ? std::min(d1, d2) : std::max(d1, d2);
                const double height = Rs > 0 ? cusp - Rs : -Rs - cusp;
                EXPECT_NEAR(height, h, 1e-9) << "R " << R << " Rs " << Rs << " h " << h;
            }
}

TEST(ScallopStepover, BullAndFlatOnCurvedSurfaces)
{
    // Bull on a convex circle: the cusp lies between the corner circles, so the stepover is
    // (D - 2r) plus the ball-of-radius-r chord.
    const double h = 0.02, Rs = 12.0;
    EXPECT_NEAR(cam::scallopStepover(cam::bullCutter(3.0, 0.5), h, Rs),
                2.0 + cam::scallopStepover(cam::ballCutter(1.0), h, Rs), 1e-12);
    EXPECT_EQ(cam::scallopStepover(cam::flatCutter(3.0), h, Rs), 3.0);
    // Flat in a concave circle of radius S: its corner edge touches at x0 + R, so the
    // bottom stays S - sqrt(S^2 - (x0 + R)^2) above the lowest point: x0 = sqrt(2 S h - h^2) - R.
    const double S = 40.0, hf = 0.05;
    EXPECT_NEAR(cam::scallopStepover(cam::flatCutter(3.0), hf, -S), 2 * (std::sqrt(2 * S * hf - hf * hf) - 1.5),
                1e-12);
    EXPECT_THROW(cam::scallopStepover(cam::flatCutter(3.0), 0.01, -S), core::UsageError);  // cannot reach the bottom
    // Bull in a concave circle: the dropped cutters meet at the cusp height h (checked by
    // dropping them on a fine tessellation of the circle, extruded along the raster).
    const Cutter bull = cam::bullCutter(3.0, 0.5);
    const double sb = cam::scallopStepover(bull, 0.05, -S);
    core::Mesh m;
    const int n = 20000;
    for (int i = 0; i <= n; ++i) {
        const double t = -0.3 + 0.6 * i / n;  // radians about the bottom
        m.addVertex(core::Vec3(S * std::sin(t), -5, S - S * std::cos(t)));
        m.addVertex(core::Vec3(S * std::sin(t), 5, S - S * std::cos(t)));
    }
    for (int i = 0; i < n; ++i) {
        const core::Index a = static_cast<core::Index>(2 * i);
        m.addQuad(a, a + 2, a + 3, a + 1);
    }
    const DropCutter dc(m);
    const double tip = dc.drop(bull, 0.5 * sb, 0.0, -1.0);
    const double cusp = tip + profile(bull, 0.5 * sb);  // the profile of the pass at x = 0
    // Chord sagitta of the 20000-segment tessellation: 40 * (0.6/20000)^2 / 8 ~ 5e-9 mm.
    EXPECT_NEAR(cusp, 0.05, 1e-7);
}
