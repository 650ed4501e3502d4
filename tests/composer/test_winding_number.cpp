// Tests of composer::WindingNumber: known answers on closed, open and overlapping soups; fast vs exact.
// SPDX-License-Identifier: GPL-3.0-or-later
#include "fresa/composer/winding_number.hpp"
#include "fresa/core/error.hpp"
#include "fresa/core/io.hpp"

#include "test_shapes.hpp"
#include "test_support.hpp"

#include <cmath>
#include <numbers>
#include <random>

using namespace fresa;
using composer::WindingNumber;
using composer::WindingNumberParams;
using core::Vec3;

namespace {

/// |fast - exact| allowed at the defaults (beta 2, order 2). Measured on these shapes and on
/// kitten.obj: max 4e-3, mean 8e-4; the error does not shrink near the surface, since
/// nodes at d = beta r exist at every scale. beta = 4 gives < 1e-3 (tested below).
constexpr double kFastTolerance = 1e-2;

/// Latitude-longitude sphere about `centre`: `rings` latitude bands, `segments` longitudes;
/// quads between rings, triangle fans at the poles, counter-clockwise seen from outside.
/// With `hemisphere` only the upper half (z >= centre.z), open along the equator.
core::Mesh sphere(const Vec3& centre, double radius, int rings, int segments, bool hemisphere = false)
{
    core::Mesh m;
    const int lastRing = hemisphere ? rings / 2 : rings - 1;  // rings of vertices 1..lastRing
    const core::Index north = m.addVertex(centre + Vec3(0, 0, radius));
    for (int i = 1; i <= lastRing; ++i) {
        const double theta = std::numbers::pi * i / rings;
        for (int k = 0; k < segments; ++k) {
            const double phi = 2 * std::numbers::pi * k / segments;
            m.addVertex(centre + radius * Vec3(std::sin(theta) * std::cos(phi), std::sin(theta) * std::sin(phi),
                                               std::cos(theta)));
        }
    }
    auto at = [&](int ring, int k) { return static_cast<core::Index>(1 + (ring - 1) * segments + (k % segments)); };
    for (int k = 0; k < segments; ++k) m.addTriangle(north, at(1, k), at(1, k + 1));
    for (int i = 1; i < lastRing; ++i)
        for (int k = 0; k < segments; ++k) m.addQuad(at(i, k), at(i + 1, k), at(i + 1, k + 1), at(i, k + 1));
    if (!hemisphere) {
        const core::Index south = m.addVertex(centre - Vec3(0, 0, radius));
        for (int k = 0; k < segments; ++k) m.addTriangle(south, at(lastRing, k + 1), at(lastRing, k));
    }
    return m;
}

/// Random points in the box [lo, hi].
std::vector<Vec3> randomPoints(const Vec3& lo, const Vec3& hi, int n, unsigned seed)
{
    std::mt19937 rng(seed);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    std::vector<Vec3> out;
    for (int i = 0; i < n; ++i) out.push_back(lo + Vec3(u(rng), u(rng), u(rng)).cwiseProduct(hi - lo));
    return out;
}

} // namespace

TEST(WindingNumber, SolidAngleOfAnOctantTriangle)
{
    // The triangle (1,0,0), (0,1,0), (0,0,1) covers one octant of the sphere about the origin.
    const Vec3 a(1, 0, 0), b(0, 1, 0), c(0, 0, 1);
    EXPECT_NEAR(WindingNumber::solidAngle(Vec3::Zero(), a, b, c), std::numbers::pi / 2, 1e-14);
    EXPECT_NEAR(WindingNumber::solidAngle(Vec3::Zero(), a, c, b), -std::numbers::pi / 2, 1e-14);
    // Seen from its own plane, a triangle subtends nothing.
    EXPECT_EQ(WindingNumber::solidAngle(Vec3(2, -1, 0), Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(0, 1, 0)), 0.0);
}

TEST(WindingNumber, ClosedBoxIsOneInsideZeroOutside)
{
    const core::Mesh box = test::boxMesh(Vec3(-1, -2, -3), Vec3(1, 2, 3));
    const WindingNumber wn(box);
    EXPECT_EQ(wn.triangleCount(), 12u);
    for (const Vec3& q : randomPoints(Vec3(-3, -4, -5), Vec3(3, 4, 5), 400, 1)) {
        const Vec3 d = q.cwiseAbs() - Vec3(1, 2, 3);
        const double signedDist = d.maxCoeff();  // <0 inside; a lower bound of |distance| outside
        if (std::abs(signedDist) < 0.05) continue;
        const double expected = signedDist < 0 ? 1.0 : 0.0;
        EXPECT_NEAR(wn.exactWindingNumber(q), expected, 1e-12) << q.transpose();
        EXPECT_NEAR(wn.windingNumber(q), expected, kFastTolerance) << q.transpose();
    }
}

TEST(WindingNumber, SphereFastAgreesWithExactAwayFromTheSurface)
{
    const core::Mesh s = sphere(Vec3(0.5, -0.25, 1.0), 10.0, 40, 64);
    const WindingNumber wn(s);
    EXPECT_GT(wn.nodeCount(), 100u);  // a real hierarchy, not one leaf
    int inside = 0, outside = 0;
    double maxError = 0.0;
    for (const Vec3& q : randomPoints(Vec3(-15, -15, -14), Vec3(16, 15, 16), 600, 2)) {
        const double r = (q - Vec3(0.5, -0.25, 1.0)).norm();
        if (r > 9.7 && r < 10.3) continue;  // the polyhedron lies between r = 9.97 and 10
        const double expected = r < 10 ? 1.0 : 0.0;
        (r < 10 ? inside : outside)++;
        const double exact = wn.exactWindingNumber(q);
        EXPECT_NEAR(exact, expected, 1e-9);
        maxError = std::max(maxError, std::abs(wn.windingNumber(q) - exact));
    }
    EXPECT_GT(inside, 50);
    EXPECT_GT(outside, 50);
    EXPECT_LT(maxError, kFastTolerance);
    // A wider far-field test (beta = 4) brings the fast path within 1e-3 of the exact one.
    WindingNumberParams precise;
    precise.beta = 4.0;
    const WindingNumber wn4(s, precise);
    double maxError4 = 0.0;
    for (const Vec3& q : randomPoints(Vec3(-15, -15, -14), Vec3(16, 15, 16), 300, 7))
        maxError4 = std::max(maxError4, std::abs(wn4.windingNumber(q) - wn4.exactWindingNumber(q)));
    EXPECT_LT(maxError4, 1e-3);
}

TEST(WindingNumber, HigherBetaAndOrderAreMoreAccurate)
{
    const core::Mesh s = sphere(Vec3::Zero(), 1.0, 30, 48);
    const auto points = randomPoints(Vec3::Constant(-1.5), Vec3::Constant(1.5), 300, 3);
    auto maxError = [&](double beta, int order) {
        WindingNumberParams p;
        p.beta = beta;
        p.order = order;
        const WindingNumber wn(s, p);
        double e = 0.0;
        for (const Vec3& q : points) e = std::max(e, std::abs(wn.windingNumber(q) - wn.exactWindingNumber(q)));
        return e;
    };
    const double order0 = maxError(2.0, 0), order2 = maxError(2.0, 2), order2Far = maxError(4.0, 2);
    EXPECT_GT(order2, 0.0);  // the expansion is really used
    EXPECT_LT(order2, 0.25 * order0);
    EXPECT_LT(order2Far, 0.25 * order2);
}

TEST(WindingNumber, OpenHemisphereIsOneHalfAtTheCentreOfItsDisk)
{
    const Vec3 centre(3, 1, -2);
    const core::Mesh dome = sphere(centre, 2.0, 32, 40, /*hemisphere=*/true);
    const WindingNumber wn(dome);
    // The rim is planar and the centre lies in its plane, inside it: exactly half of the sphere.
    EXPECT_NEAR(wn.exactWindingNumber(centre), 0.5, 1e-12);
    EXPECT_NEAR(wn.windingNumber(centre), 0.5, kFastTolerance);
    // Any point of the disk's plane inside the rim sees the same half.
    EXPECT_NEAR(wn.exactWindingNumber(centre + Vec3(0.7, -0.4, 0)), 0.5, 1e-12);
    EXPECT_NEAR(wn.windingNumber(centre + Vec3(0.7, -0.4, 0)), 0.5, kFastTolerance);
    // Far away it tends to 0; along the axis below the rim it is below one half.
    EXPECT_NEAR(wn.windingNumber(centre + Vec3(0, 0, 500)), 0.0, 1e-4);
    EXPECT_LT(wn.windingNumber(centre - Vec3(0, 0, 1)), 0.5);
    EXPECT_GT(wn.windingNumber(centre - Vec3(0, 0, 1)), 0.0);
}

TEST(WindingNumber, DomePlusLidMakesAClosedSurface)
{
    // An open soup plus the disk that closes it: the sums are the closed solid's 0 or 1.
    const Vec3 centre(0, 0, 0);
    const int segments = 40;
    core::Mesh dome = sphere(centre, 2.0, 32, segments, true);
    core::Mesh lid;
    lid.vertices = dome.vertices;
    const auto rimStart = static_cast<core::Index>(dome.vertexCount() - segments);
    const core::Index mid = lid.addVertex(centre);
    for (int k = 0; k < segments; ++k)  // normals -z: outward for the closed half-ball
        lid.addTriangle(mid, rimStart + (k + 1) % segments, rimStart + k);
    const WindingNumber wDome(dome), wLid(lid);
    for (const Vec3& q : randomPoints(Vec3(-3, -3, -2), Vec3(3, 3, 3), 300, 4)) {
        const double r = q.norm();
        if (std::abs(r - 2.0) < 0.1 || std::abs(q.z()) < 0.1) continue;
        const double expected = (r < 2 && q.z() > 0) ? 1.0 : 0.0;
        EXPECT_NEAR(wDome.exactWindingNumber(q) + wLid.exactWindingNumber(q), expected, 1e-9) << q.transpose();
        EXPECT_NEAR(wDome.windingNumber(q) + wLid.windingNumber(q), expected, kFastTolerance) << q.transpose();
        // Each open part alone is fractional somewhere: it is a real open-surface test.
    }
    EXPECT_GT(std::abs(wDome.windingNumber(Vec3(0, 0, 1)) - 1.0), 0.05);
}

TEST(WindingNumber, OverlappingComponentsAddUp)
{
    core::Mesh two = sphere(Vec3(-1, 0, 0), 2.0, 24, 32);
    const core::Mesh other = sphere(Vec3(1, 0, 0), 2.0, 24, 32);
    const auto offset = static_cast<core::Index>(two.vertexCount());
    for (const Vec3& p : other.vertices) two.addVertex(p);
    for (std::size_t f = 0; f < other.faceCount(); ++f) {
        std::vector<core::Index> idx(other.face(f).begin(), other.face(f).end());
        for (auto& i : idx) i += offset;
        two.addFace(idx);
    }
    const WindingNumber wn(two);
    const std::pair<Vec3, double> cases[] = {{Vec3(0, 0, 0), 2.0},      // in both
                                             {Vec3(-2.5, 0, 0), 1.0},   // in the left one only
                                             {Vec3(2.5, 0.5, 0), 1.0},  // in the right one only
                                             {Vec3(0, 2.5, 0), 0.0}};   // outside both
    for (const auto& [q, expected] : cases) {
        EXPECT_NEAR(wn.exactWindingNumber(q), expected, 1e-9) << q.transpose();
        EXPECT_NEAR(wn.windingNumber(q), expected, kFastTolerance) << q.transpose();
    }
}

TEST(WindingNumber, FaceSubsetAndErrors)
{
    const core::Mesh box = test::boxMesh(Vec3(0, 0, 0), Vec3(1, 1, 1));
    const std::vector<core::Index> topOnly{5};  // +Z face alone: an open square
    const WindingNumber wn(box, topOnly);
    EXPECT_EQ(wn.triangleCount(), 2u);
    // Seen from the centre of the cube, one face of six subtends a sixth of the sphere.
    EXPECT_NEAR(wn.exactWindingNumber(Vec3(0.5, 0.5, 0.5)), 1.0 / 6.0, 1e-12);
    const std::vector<core::Index> bad{0, 6};
    EXPECT_THROW(WindingNumber(box, bad), core::InputError);
    WindingNumberParams p;
    p.beta = 0.5;
    EXPECT_THROW(WindingNumber(box, p), core::UsageError);
    EXPECT_EQ(WindingNumber(core::Mesh{}).windingNumber(Vec3::Zero()), 0.0);
}

TEST(WindingNumber, BatchMatchesSingleQueriesAndCancels)
{
    const core::Mesh s = sphere(Vec3::Zero(), 1.0, 20, 30);
    const WindingNumber wn(s);
    const auto points = randomPoints(Vec3::Constant(-2), Vec3::Constant(2), 40000, 5);
    core::NullProgress progress;
    const std::vector<double> batch = wn.windingNumbers(points, progress);
    ASSERT_EQ(batch.size(), points.size());
    for (std::size_t i = 0; i < points.size(); i += 97) EXPECT_EQ(batch[i], wn.windingNumber(points[i]));  // bitwise
    EXPECT_EQ(wn.windingNumbers(points, progress), batch);
    core::NullProgress cancelled;
    cancelled.requestCancel();
    EXPECT_THROW(wn.windingNumbers(points, cancelled), core::Cancelled);
}

TEST(WindingNumber, KittenFastMatchesBruteForce)
{
    FRESA_REQUIRE_SHARED_MESHES(dir);
    const core::Mesh kitten = core::readMesh(dir / "kitten.obj");
    const WindingNumber wn(kitten);
    const core::BoundingBox box = kitten.bounds();
    const Vec3 margin = 0.1 * box.size();
    const auto points = randomPoints(box.min - margin, box.max + margin, 300, 6);
    double maxError = 0.0, sumError = 0.0;
    int inside = 0;
    for (const Vec3& q : points) {
        const double exact = wn.exactWindingNumber(q);
        const double e = std::abs(wn.windingNumber(q) - exact);
        maxError = std::max(maxError, e);
        sumError += e;
        inside += exact > 0.5;
        // kitten.obj is a closed, consistently oriented surface: the exact value is an integer.
        EXPECT_NEAR(exact, std::round(exact), 1e-6) << q.transpose();
    }
    std::cout << "    kitten: " << wn.triangleCount() << " triangles, " << inside << "/300 inside, max |fast - exact| "
              << maxError << ", mean " << sumError / 300 << "\n";
    EXPECT_GT(inside, 20);
    EXPECT_LT(maxError, kFastTolerance);
    EXPECT_LT(sumError / 300, 2e-3);
}
