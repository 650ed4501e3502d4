// SPDX-License-Identifier: GPL-3.0-or-later
// Detail recovery (seed A.3.4, eq. A.6) on height-field sheets with known answers: the
// details come back where no constraint binds; with a tilted chart direction every face
// stays millable although the original's steep sides are not; bad inputs are refused.
#include "fresa/cam/detail_recovery.hpp"

#include "fresa/core/error.hpp"

#include "test_support.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <functional>

namespace fresa::cam {
namespace {

using core::Vec3;

/// A 20 x 20 mm sheet z = height(x, y), n x n vertices, triangles counter-clockwise seen
/// from +Z (normals up).
core::Mesh sheet(int n, const std::function<double(double, double)>& height)
{
    core::Mesh m;
    for (int j = 0; j < n; ++j)
        for (int i = 0; i < n; ++i) {
            const double x = 20.0 * i / (n - 1), y = 20.0 * j / (n - 1);
            m.addVertex(Vec3(x, y, height(x, y)));
        }
    const auto v = [n](int i, int j) { return static_cast<core::Index>(j * n + i); };
    for (int j = 0; j + 1 < n; ++j)
        for (int i = 0; i + 1 < n; ++i) {
            m.addTriangle(v(i, j), v(i + 1, j), v(i + 1, j + 1));
            m.addTriangle(v(i, j), v(i + 1, j + 1), v(i, j + 1));
        }
    return m;
}

double base(double x, double y) { return 0.02 * (x - 10) * (x - 10) + 0.01 * y * y; }
/// Short-wave bumps, 0.8 mm high, about 2.9 mm long: what a Taubin filter removes.
double bumps(double x, double y) { return base(x, y) + 0.8 * std::sin(2.2 * x) * std::sin(2.2 * y); }

double facing(const core::Mesh& m, std::size_t f, const Vec3& l)
{
    const core::Index* c = &m.faceIndices[m.faceStart[f]];
    return (m.vertices[c[1]] - m.vertices[c[0]]).cross(m.vertices[c[2]] - m.vertices[c[0]]).dot(l);
}

TEST(DetailRecovery, TheDetailsComeBackWhereNoConstraintBinds)
{
    const core::Mesh original = sheet(41, bumps), filtered = sheet(41, base);
    const std::vector<Vec3> up(original.faceCount(), Vec3::UnitZ());
    for (std::size_t f = 0; f < original.faceCount(); ++f) ASSERT_GT(facing(original, f, up[f]), 0);  // a height field
    core::NullProgress progress;
    DetailRecoveryParams p;
    p.iterations = 400;
    const DetailRecoveryResult r = recoverDetail(original, filtered, up, p, progress);
    EXPECT_TRUE(r.nonVisibleFaces.empty());
    EXPECT_GT(r.filteredMeanDistance, 0.005);
    // The short waves are restored: most of the distance to the original is gone.
    EXPECT_LT(r.meanDistance, 0.2 * r.filteredMeanDistance);
    EXPECT_LT(r.maxDistance, r.filteredMaxDistance);
    EXPECT_GT(r.sweeps, 1);
    // Same bits again.
    const DetailRecoveryResult again = recoverDetail(original, filtered, up, p, progress);
    EXPECT_EQ(again.restored.vertices, r.restored.vertices);
}

TEST(DetailRecovery, ATiltedChartDirectionKeepsEveryFaceMillable)
{
    const core::Mesh original = sheet(41, bumps), filtered = sheet(41, base);
    // Elevation tilted 60 degrees from Z: the bumps' far sides face away from it.
    const Vec3 l = Vec3(std::sin(1.05), 0, std::cos(1.05)).normalized();
    const std::vector<Vec3> dirs(original.faceCount(), l);
    std::size_t hidden = 0;
    for (std::size_t f = 0; f < original.faceCount(); ++f) {
        hidden += facing(original, f, l) < 0;
        ASSERT_GT(facing(filtered, f, l), 0) << f;  // the filtered sheet is millable along l
    }
    ASSERT_GT(hidden, 50u) << "the test needs original faces that l does not see";
    core::NullProgress progress;
    const DetailRecoveryResult r = recoverDetail(original, filtered, dirs, {}, progress);
    EXPECT_TRUE(r.nonVisibleFaces.empty()) << r.nonVisibleFaces.size() << " faces";
    for (std::size_t f = 0; f < r.restored.faceCount(); ++f) ASSERT_GE(facing(r.restored, f, l), 0) << f;
    // Closer to the original than the filtered sheet, though not as close as without the
    // constraint.
    EXPECT_LT(r.meanDistance, 0.8 * r.filteredMeanDistance);
    DetailRecoveryParams p;
    p.iterations = 400;
    const DetailRecoveryResult free =
        recoverDetail(original, filtered, std::vector<Vec3>(original.faceCount(), Vec3::UnitZ()), p, progress);
    EXPECT_GT(r.meanDistance, free.meanDistance);
}

TEST(DetailRecovery, AFaceAlreadyHiddenIsReportedAndNotMadeWorse)
{
    const core::Mesh original = sheet(9, bumps), filtered = sheet(9, base);
    std::vector<Vec3> dirs(original.faceCount(), Vec3::UnitZ());
    dirs[5] = -Vec3::UnitZ();  // a face assigned to a direction that cannot see it
    const double before = facing(filtered, 5, dirs[5]);
    ASSERT_LT(before, 0);
    core::NullProgress progress;
    const DetailRecoveryResult r = recoverDetail(original, filtered, dirs, {}, progress);
    ASSERT_EQ(r.nonVisibleFaces, std::vector<std::uint32_t>{5});
    EXPECT_GT(r.nonVisibleArea, 0);
    EXPECT_GE(facing(r.restored, 5, dirs[5]), before - 1e-12);
}

TEST(DetailRecovery, MismatchedInputsAndBadParametersAreRefused)
{
    const core::Mesh a = sheet(9, bumps), b = sheet(10, base);
    core::NullProgress progress;
    const std::vector<Vec3> up(a.faceCount(), Vec3::UnitZ());
    EXPECT_THROW((void)recoverDetail(a, b, up, {}, progress), core::InputError);
    EXPECT_THROW((void)recoverDetail(a, a, std::vector<Vec3>(3, Vec3::UnitZ()), {}, progress), core::InputError);
    DetailRecoveryParams p;
    p.iterations = 0;
    EXPECT_THROW((void)recoverDetail(a, a, up, p, progress), core::UsageError);
    EXPECT_THROW(detailRecoveryParamTable().set(p, "recovery-tolerance", "-1"), core::UsageError);
}

} // namespace
} // namespace fresa::cam
