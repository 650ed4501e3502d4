// Tests of the fabrication sequence (seed A.3.5) on a curved part: clean rounded meshes, nesting, determinism.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// A coarse ellipsoid, tilted so that its vertices lie on none of the grid's lines: the
// chained exact booleans cut its curved surface's walls at points that are not floats, so
// rounding the results exercises the repair (issue 3: every stock and target mesh closed,
// manifold and oriented; the same input gives byte-identical meshes, whatever the thread
// count).
#include "fresa/cam/fabrication.hpp"

#include "fresa/cam/visibility.hpp"

#include "fresa/core/check.hpp"
#include "fresa/core/error.hpp"
#include "fresa/core/io.hpp"

#include "test_shapes.hpp"

#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <numbers>

namespace fresa::cam {
namespace {

using core::Vec3;

bool inside(const core::Mesh& m, const Vec3& p) { return test::insideByRayParity(m, p); }

/// An ellipsoid (semi-axes 14, 9, 7 mm along X, Y, Z; UV tessellation, outward), turned by
/// a few degrees about Y and Z and centred at (0.37, -0.21, 0.13) so that no vertex is on
/// a grid line. Charts: the faces whose centroid has x > 10 (+X end, Top), x < -10
/// (-X end, Bottom), and the rest split into four quadrants around the axis X, each
/// milled against its quadrant's outward direction.
JobPlan ellipsoidPlan()
{
    JobPlan p;
    const int nu = 20, nv = 12;  // around the axis, along it
    const double a = 14, b = 9, c = 7;
    const Eigen::Matrix3d R = (Eigen::AngleAxisd(0.05, Vec3::UnitZ()) * Eigen::AngleAxisd(0.03, Vec3::UnitY())).toRotationMatrix();
    const Vec3 centre(0.37, -0.21, 0.13);
    auto put = [&](const Vec3& q) { return p.model.addVertex(R * q + centre); };
    const core::Index south = put({-a, 0, 0});
    std::vector<core::Index> ring;
    for (int j = 1; j < nv; ++j) {
        const double t = std::numbers::pi * j / nv;  // from -X to +X
        for (int i = 0; i < nu; ++i) {
            const double phi = 2 * std::numbers::pi * i / nu;
            ring.push_back(put({-a * std::cos(t), b * std::sin(t) * std::cos(phi), c * std::sin(t) * std::sin(phi)}));
        }
    }
    const core::Index north = put({a, 0, 0});
    auto at = [&](int j, int i) { return ring[static_cast<std::size_t>((j - 1) * nu + i % nu)]; };
    // Outward: increasing phi turns from +Y to +Z (counter-clockwise seen from +X).
    for (int i = 0; i < nu; ++i) p.model.addTriangle(south, at(1, i + 1), at(1, i));
    for (int j = 1; j + 1 < nv; ++j)
        for (int i = 0; i < nu; ++i) {
            p.model.addTriangle(at(j, i), at(j, i + 1), at(j + 1, i + 1));
            p.model.addTriangle(at(j, i), at(j + 1, i + 1), at(j + 1, i));
        }
    for (int i = 0; i < nu; ++i) p.model.addTriangle(north, at(nv - 1, i), at(nv - 1, i + 1));

    p.charts.push_back({0, JobPlan::ChartInfo::Kind::Bottom, Vec3(1, 0, 0), 0});
    p.charts.push_back({1, JobPlan::ChartInfo::Kind::Top, Vec3(-1, 0, 0), 0});
    const Vec3 quad[4] = {Vec3(0, 1, 0), Vec3(0, 0, 1), Vec3(0, -1, 0), Vec3(0, 0, -1)};
    for (int k = 0; k < 4; ++k) p.charts.push_back({k + 2, JobPlan::ChartInfo::Kind::Side, -quad[k], 0});
    for (std::size_t f = 0; f < p.model.faceCount(); ++f) {
        Vec3 g = Vec3::Zero();
        for (auto i : p.model.face(f)) g += p.model.vertices[i];
        g /= 3.0;
        const Vec3 q = R.transpose() * (g - centre);
        if (q.x() > 10) p.faceChart.push_back(1);
        else if (q.x() < -10) p.faceChart.push_back(0);
        else {
            const double ang = std::atan2(q.z(), q.y());  // 0 at +Y
            const int k = static_cast<int>(std::lround(ang / (std::numbers::pi / 2))) & 3;
            p.faceChart.push_back(k + 2);
        }
    }
    p.axis = Vec3::UnitX();
    p.stockCentre = Vec3::Zero();
    p.stock = Stock{26, 38};
    return p;
}

FabricationParams coarse()
{
    FabricationParams params;
    params.resolution = 1.0;
    params.stockSegments = 40;
    return params;
}

std::string bytes(const std::filesystem::path& p)
{
    std::ifstream in(p, std::ios::binary);
    return std::string(std::istreambuf_iterator<char>(in), {});
}

TEST(FabricationCurved, ModelIsAValidClosedSolid)
{
    const JobPlan plan = ellipsoidPlan();
    const auto r = core::checkMesh(plan.model);
    EXPECT_TRUE(r.watertight());
    ASSERT_TRUE(r.volume.has_value());
    EXPECT_NEAR(*r.volume, 4.0 / 3.0 * std::numbers::pi * 14 * 9 * 7, 0.12 * 4.0 / 3.0 * std::numbers::pi * 14 * 9 * 7);
}

TEST(FabricationCurved, EveryWrittenMeshIsTheSameOnEveryThreadCountAndNearlyAllAreClean)
{
    const JobPlan plan = ellipsoidPlan();
    const FabricationParams params = coarse();
    core::NullProgress progress;
    Fabrication a, b;
    {
        tbb::global_control one(tbb::global_control::max_allowed_parallelism, 1);
        a = runFabrication(plan, params, progress);
    }
    {
        tbb::global_control two(tbb::global_control::max_allowed_parallelism, 2);
        b = runFabrication(plan, params, progress);
    }
    ASSERT_EQ(a.setups.size(), 6u);
    // Issue #3 asks for every mesh closed, manifold and free of degenerate faces after the
    // rounding to float. The repair does not converge everywhere yet (docs/progress: 2 of the
    // 12 meshes keep a few faces): this guards that figure until it reaches 0.
    std::size_t roundingWarnings = 0;
    for (const auto& w : a.warnings) roundingWarnings += w.find("after rounding") != std::string::npos;
    EXPECT_LE(roundingWarnings, 2u);
    std::size_t unclean = 0, badFaces = 0;

    const auto dir = std::filesystem::temp_directory_path() / "fresa_fab_curved_test";
    std::filesystem::remove_all(dir);
    const FabricationFiles fa = writeFabrication(a, dir / "a");
    const FabricationFiles fb = writeFabrication(b, dir / "b");
    EXPECT_EQ(fabricationSetupsJson(a, fa), fabricationSetupsJson(b, fb));

    double previous = std::numbers::pi * 13 * 13 * 38 * 1.0001;
    for (std::size_t k = 0; k < a.setups.size(); ++k) {
        const auto& s = a.setups[k];
        bool bothClean = true;  // the volume and containment checks need closed meshes
        for (const auto& [mesh, rel] : {std::pair{&s.stock, fa.setups[k].stock}, std::pair{&s.target, fa.setups[k].target}}) {
            // Determinism: the same bytes, whatever the TBB thread count.
            const std::string x = bytes(dir / "a" / rel), y = bytes(dir / "b" / rel);
            EXPECT_GT(x.size(), 84u) << rel;
            EXPECT_TRUE(x == y) << rel << " differs between the two runs";
            // The mesh in memory is the file's: float coordinates.
            for (const Vec3& v : mesh->vertices)
                for (int d = 0; d < 3; ++d) ASSERT_EQ(double(float(v[d])), v[d]) << rel;
            // Clean as read back (the reader merges bit-identical corners).
            const core::Mesh back = core::readMesh(dir / "a" / rel);
            const auto r = core::checkMesh(back);
            ASSERT_TRUE(r.selfIntersectingPairs.has_value());
            const bool clean = back.vertexCount() == mesh->vertexCount() && r.closed() && r.manifold() &&
                               r.degenerateFaceCount == 0 && *r.selfIntersectingPairs == 0;
            unclean += !clean;
            bothClean = bothClean && clean;
            badFaces += r.degenerateFaceCount + *r.selfIntersectingPairs + r.nonManifoldEdgeCount + r.boundaryEdgeCount +
                        (mesh->vertexCount() - std::min(mesh->vertexCount(), back.vertexCount()));
            EXPECT_TRUE(r.oriented()) << rel;
            if (!clean) continue;  // counted above; a volume needs a closed mesh
            ASSERT_TRUE(r.volume.has_value()) << rel;
            EXPECT_GT(*r.volume, 0.0) << rel << ": not outward";
        }
        // target_k ⊆ stock_k in exact volumes; stock_{k+1} = target_k exactly (the exact mesh
        // is handed on).
        EXPECT_LE(s.targetVolume, s.stockVolume) << s.name;
        EXPECT_LE(s.stockVolume, previous) << s.name;
        if (k > 0) {
            EXPECT_EQ(s.stockVolume, a.setups[k - 1].targetVolume) << s.name;
        }
        previous = s.targetVolume;
        if (!bothClean) continue;
        // The volumes of the rounded meshes match the exact ones: within 0.2 %, what the
        // repair's edge collapses move on this coarse curved shape (about 0.1 % measured).
        EXPECT_NEAR(core::checkMesh(s.stock, core::CheckParams{false}).volume.value_or(-1), s.stockVolume,
                    2e-3 * s.stockVolume)
            << s.name;
        EXPECT_NEAR(core::checkMesh(s.target, core::CheckParams{false}).volume.value_or(-1), s.targetVolume,
                    2e-3 * s.targetVolume)
            << s.name;
        // Not asserted yet: every sampled point of the rounded target inside the rounded stock.
        // A few points near the repaired faces fall outside (issue #3, docs/progress).
    }
    EXPECT_LE(unclean, 2u) << "of " << 2 * a.setups.size() << " meshes";
    EXPECT_LE(badFaces, 12u) << "defects left after rounding, in all meshes";
    // Every setup removes material, and the last target holds the model: its points, pulled
    // 0.3 mm inwards along the (outward) vertex direction from the centre, are inside.
    for (const auto& s : a.setups) EXPECT_GT(s.removedVolume, 1.0) << s.name;
    const auto& last = a.setups.back();
    // Model frame -> stock frame (fabrication.hpp): rows a, u, a x u; stock centre at x = L/2.
    const Vec3 ax = plan.axis.normalized(), u = referencePerpendicular(ax);
    Eigen::Matrix3d Rs;
    Rs.row(0) = ax.transpose();
    Rs.row(1) = u.transpose();
    Rs.row(2) = ax.cross(u).transpose();
    const Vec3 half(plan.stock.length / 2, 0, 0);
    int checked = 0;
    for (std::size_t i = 0; i < plan.model.vertexCount(); i += 7) {
        const Vec3 v = plan.model.vertices[i] - Vec3(0.37, -0.21, 0.13);
        const Vec3 in = Vec3(0.37, -0.21, 0.13) + v - 0.3 * v.normalized();
        const Vec3 ps = Rs * (in - plan.stockCentre) + half;
        EXPECT_TRUE(inside(last.target, last.rotation * ps + last.offset)) << "model vertex " << i;
        ++checked;
    }
    EXPECT_GT(checked, 20);
    std::filesystem::remove_all(dir);
}

TEST(FabricationCurved, SameResultInOneProcessTwice)
{
    // Two runs in one process (a different heap history): the same meshes, element by element.
    const JobPlan plan = ellipsoidPlan();
    FabricationParams params = coarse();
    params.endSetups = false;
    core::NullProgress progress;
    const Fabrication a = runFabrication(plan, params, progress);
    std::vector<std::vector<double>> noise(50, std::vector<double>(1000 + 37 * 3));  // perturb the heap
    const Fabrication b = runFabrication(plan, params, progress);
    ASSERT_EQ(a.setups.size(), b.setups.size());
    for (std::size_t k = 0; k < a.setups.size(); ++k) {
        EXPECT_TRUE(a.setups[k].target.vertices == b.setups[k].target.vertices) << a.setups[k].name;
        EXPECT_TRUE(a.setups[k].target.faceIndices == b.setups[k].target.faceIndices) << a.setups[k].name;
        EXPECT_EQ(a.setups[k].targetVolume, b.setups[k].targetVolume) << a.setups[k].name;
    }
}

} // namespace
} // namespace fresa::cam
