// Tests of chart boundary smoothing with face splitting (seed A.3.3, Fig. A.8): zig-zag cuts on a cylinder become straight, the surface does not change, the charts stay valid.
// SPDX-License-Identifier: GPL-3.0-or-later
#include "fresa/cam/boundary_smoothing.hpp"

#include "fresa/cam/axis.hpp"
#include "fresa/cam/ray_scene.hpp"
#include "fresa/cam/saliency.hpp"
#include "fresa/cam/segment.hpp"
#include "fresa/cam/visibility.hpp"
#include "fresa/core/error.hpp"
#include "fresa/core/io.hpp"
#include "fresa/core/progress.hpp"

#include "test_support.hpp"

#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <numbers>
#include <numeric>
#include <utility>
#include <vector>

namespace {

using namespace fresa;
using cam::BoundarySmoothingParams;
using cam::BoundarySmoothingResult;
using core::Index;
using core::Mesh;
using core::Vec3;

constexpr int kSegments = 32, kRows = 10;
constexpr double kRadius = 10, kLength = 20;

// Closed cylinder about Z: kRows rows of kSegments quads (two triangles each) on the side,
// fans on the caps. Side face of cell (row r, column i): 2 (r kSegments + i) and + 1; then
// the top fan (kSegments faces, column i), then the bottom fan.
Mesh tube()
{
    Mesh m;
    for (int r = 0; r <= kRows; ++r)
        for (int i = 0; i < kSegments; ++i) {
            const double phi = 2 * std::numbers::pi * i / kSegments;
            m.addVertex(Vec3(kRadius * std::cos(phi), kRadius * std::sin(phi), kLength * r / kRows));
        }
    auto v = [](int r, int i) { return static_cast<Index>(r * kSegments + (i % kSegments)); };
    for (int r = 0; r < kRows; ++r)
        for (int i = 0; i < kSegments; ++i) {
            m.addTriangle(v(r, i), v(r, i + 1), v(r + 1, i + 1));
            m.addTriangle(v(r, i), v(r + 1, i + 1), v(r + 1, i));
        }
    const Index ct = m.addVertex(Vec3(0, 0, kLength)), cb = m.addVertex(Vec3(0, 0, 0));
    for (int i = 0; i < kSegments; ++i) m.addTriangle(ct, v(kRows, i), v(kRows, i + 1));
    for (int i = 0; i < kSegments; ++i) m.addTriangle(cb, v(0, i + 1), v(0, i));
    return m;
}

// Column of a face of tube(): side cells and cap fan triangles alike.
int column(std::size_t f)
{
    const std::size_t side = 2 * kRows * kSegments;
    return f < side ? static_cast<int>((f / 2) % kSegments) : static_cast<int>((f - side) % kSegments);
}
int row(std::size_t f) { return f < 2u * kRows * kSegments ? static_cast<int>(f / 2 / kSegments) : -1; }

// Two charts cut by the plane x = 0 (columns 8..23 are x < 0); with `zigzag` the even rows
// put the cut one column further, so both side boundaries zig-zag.
std::vector<int> halves(const Mesh& m, bool zigzag)
{
    std::vector<int> chart(m.faceCount());
    for (std::size_t f = 0; f < m.faceCount(); ++f) {
        const int i = column(f);
        int c = i >= 8 && i < 24 ? 1 : 0;
        if (zigzag && row(f) >= 0 && row(f) % 2 == 0) {
            if (i == 8) c = 0;
            if (i == 24) c = 1;
        }
        chart[f] = c;
    }
    return chart;
}

double volume(const Mesh& m)
{
    double v = 0;
    for (std::size_t f = 0; f < m.faceCount(); ++f) {
        const auto c = m.face(f);
        v += m.vertices[c[0]].dot(m.vertices[c[1]].cross(m.vertices[c[2]])) / 6.0;
    }
    return v;
}

// Every directed edge once, its reverse once: closed, oriented 2-manifold.
bool closedManifold(const Mesh& m)
{
    std::map<std::pair<Index, Index>, int> directed;
    for (std::size_t f = 0; f < m.faceCount(); ++f) {
        const auto c = m.face(f);
        for (int k = 0; k < 3; ++k) ++directed[{c[k], c[(k + 1) % 3]}];
    }
    for (const auto& [e, n] : directed) {
        if (n != 1) return false;
        const auto it = directed.find({e.second, e.first});
        if (it == directed.end() || it->second != 1) return false;
    }
    return true;
}

// Number of connected components (across edges) of each chart.
std::vector<int> chartComponents(const Mesh& m, const std::vector<int>& chart)
{
    std::vector<std::uint32_t> parent(m.faceCount());
    std::iota(parent.begin(), parent.end(), 0u);
    auto find = [&](std::uint32_t x) {
        while (parent[x] != x) x = parent[x] = parent[parent[x]];
        return x;
    };
    std::map<std::pair<Index, Index>, std::uint32_t> firstFace;
    for (std::size_t f = 0; f < m.faceCount(); ++f) {
        const auto c = m.face(f);
        for (int k = 0; k < 3; ++k) {
            const auto key = std::minmax(c[k], c[(k + 1) % 3]);
            const auto [it, fresh] = firstFace.emplace(key, static_cast<std::uint32_t>(f));
            if (!fresh && chart[it->second] == chart[f]) parent[find(static_cast<std::uint32_t>(f))] = find(it->second);
        }
    }
    std::vector<int> comps(static_cast<std::size_t>(*std::max_element(chart.begin(), chart.end()) + 1), 0);
    for (std::size_t f = 0; f < m.faceCount(); ++f)
        if (find(static_cast<std::uint32_t>(f)) == f) ++comps[static_cast<std::size_t>(chart[f])];
    return comps;
}

// The invariants every result must keep: same surface, conforming, valid charts, no slivers.
void expectInvariants(const Mesh& m, const std::vector<int>& chart, const BoundarySmoothingResult& r,
                      const cam::ChartRule& rule)
{
    const Mesh refined = cam::refineMesh(r.refinement, m);
    ASSERT_EQ(r.faceChart.size(), refined.faceCount());
    EXPECT_NEAR(refined.surfaceArea(), m.surfaceArea(), 1e-9 * m.surfaceArea());
    EXPECT_NEAR(volume(refined), volume(m), 1e-9 * std::abs(volume(m)));
    EXPECT_TRUE(closedManifold(refined));
    EXPECT_EQ(chartComponents(refined, r.faceChart), chartComponents(m, chart));
    for (std::size_t g = 0; g < refined.faceCount(); ++g) {
        const std::uint32_t p = r.refinement.faceParent[g];
        ASSERT_LT(p, m.faceCount());
        if (g > 0) {
            EXPECT_GE(p, r.refinement.faceParent[g - 1]);
        }
        const int c = r.faceChart[g];
        EXPECT_TRUE(c == chart[p] || !rule || rule(p, c)) << "face " << g << " of parent " << p << " in chart " << c;
        // Same plane and orientation as the parent, and not a sliver (min split 0.1 bounds the area share).
        const Vec3 n = refined.faceVectorArea(g), np = m.faceVectorArea(p);
        EXPECT_GT(n.normalized().dot(np.normalized()), 1 - 1e-9);
        EXPECT_GT(n.norm(), 1e-3 * np.norm()) << "sliver " << g;
    }
    for (std::size_t v = 0; v < r.refinement.vertexCount(); ++v) {
        const auto& w = r.refinement.vertexWeights[v];
        EXPECT_NEAR(w[0] + w[1] + w[2], 1.0, 1e-12);
        for (const double x : w) EXPECT_GE(x, 0.0);
    }
}

TEST(BoundarySmoothing, ZigZagCutOnACylinderBecomesStraight)
{
    const Mesh m = tube();
    ASSERT_TRUE(closedManifold(m));
    const std::vector<int> chart = halves(m, true);
    core::NullProgress progress;
    const BoundarySmoothingResult r = cam::smoothBoundaries(m, chart, {}, BoundarySmoothingParams{}, progress);
    // Known lengths: the plane x = 0 cuts the tube along two 20 mm generatrices and four
    // 10 mm cap radii (80 mm); the zig-zag adds ten 1.96 mm rim chords per side line.
    const double chord = 2 * kRadius * std::sin(std::numbers::pi / kSegments);
    const double ideal = 2 * kLength + 4 * kRadius, zigzag = ideal + 2 * 10 * chord;
    EXPECT_NEAR(r.lengthBefore, zigzag, 1e-9);
    EXPECT_NEAR(cam::chartBoundaryLength(m, chart), zigzag, 1e-9);
    EXPECT_LT(r.lengthAfter, 1.06 * ideal);
    EXPECT_LT(r.lengthAfter, 0.75 * zigzag);
    EXPECT_GT(r.lengthAfter, 0.99 * ideal);  // no shortcut leaves the surface
    EXPECT_GT(r.refinement.faceCount(), m.faceCount());
    EXPECT_EQ(r.keptFaces, 0u);
    expectInvariants(m, chart, r, {});
    std::printf("zig-zag: boundary %.3f -> %.3f mm (ideal %.3f), faces %zu -> %zu, %d rounds\n", r.lengthBefore,
                r.lengthAfter, ideal, m.faceCount(), r.refinement.faceCount(), r.rounds);
    // Deterministic: the same bits twice.
    const BoundarySmoothingResult again = cam::smoothBoundaries(m, chart, {}, BoundarySmoothingParams{}, progress);
    EXPECT_EQ(again.refinement.faces, r.refinement.faces);
    EXPECT_EQ(again.refinement.vertexWeights, r.refinement.vertexWeights);
    EXPECT_EQ(again.faceChart, r.faceChart);
    EXPECT_EQ(cam::refineMesh(again.refinement, m), cam::refineMesh(r.refinement, m));
}

TEST(BoundarySmoothing, StraightCutStaysStraight)
{
    const Mesh m = tube();
    const std::vector<int> chart = halves(m, false);
    core::NullProgress progress;
    const BoundarySmoothingResult r = cam::smoothBoundaries(m, chart, {}, BoundarySmoothingParams{}, progress);
    EXPECT_NEAR(r.lengthBefore, 2 * kLength + 4 * kRadius, 1e-9);
    EXPECT_LT(r.lengthAfter, 1.03 * r.lengthBefore);
    expectInvariants(m, chart, r, {});
}

TEST(BoundarySmoothing, PiecesStayVisibleFromTheirChart)
{
    // Chart 0 is milled travelling along -X, chart 1 along +X: a face may only join a chart
    // whose direction it faces (n . d < 0), or keep its own (the zig-zag teeth do not face
    // theirs, as after a small-chart merge).
    const Mesh m = tube();
    const std::vector<int> chart = halves(m, true);
    const std::vector<Vec3> travel{Vec3(-1, 0, 0), Vec3(1, 0, 0)};
    const cam::ChartRule rule = [&](std::size_t f, int c) {
        return m.faceVectorArea(f).normalized().dot(travel[static_cast<std::size_t>(c)]) < -1e-9;
    };
    core::NullProgress progress;
    const BoundarySmoothingResult r = cam::smoothBoundaries(m, chart, rule, BoundarySmoothingParams{}, progress);
    expectInvariants(m, chart, r, rule);
    // The teeth may only move back to chart 1 and the cells past x = 0 may not join chart 0:
    // the boundary settles on the visibility limit, the plane x = 0 itself (80 mm).
    EXPECT_NEAR(r.lengthAfter, 2 * kLength + 4 * kRadius, 1e-3);
    // Without the rule the boundary moves past x = 0 on some faces; with it no face facing
    // only +X (n.x > 0) gains chart 1 and no face with n.x < 0 gains chart 0.
    for (std::size_t g = 0; g < r.faceChart.size(); ++g) {
        const std::uint32_t p = r.refinement.faceParent[g];
        if (r.faceChart[g] != chart[p]) {
            const double nx = m.faceVectorArea(p).x();
            EXPECT_TRUE(r.faceChart[g] == 0 ? nx > 0 : nx < 0) << g;
        }
    }
    std::printf("with visibility: boundary %.3f -> %.3f mm, %zu faces kept whole\n", r.lengthBefore, r.lengthAfter,
                r.keptFaces);
}

TEST(BoundarySmoothing, ThreeChartsMeetingAtTheCaps)
{
    // Thirds by angle with zig-zags; all three charts meet at both cap centres.
    const Mesh m = tube();
    std::vector<int> chart(m.faceCount());
    for (std::size_t f = 0; f < m.faceCount(); ++f) {
        int i = column(f);
        if (row(f) >= 0 && row(f) % 2 == 1) i = (i + 1) % kSegments;
        chart[f] = i < 11 ? 0 : i < 22 ? 1 : 2;
    }
    core::NullProgress progress;
    const BoundarySmoothingResult r = cam::smoothBoundaries(m, chart, {}, BoundarySmoothingParams{}, progress);
    expectInvariants(m, chart, r, {});
    EXPECT_LT(r.lengthAfter, 0.85 * r.lengthBefore);
    std::printf("three charts: boundary %.3f -> %.3f mm, faces %zu -> %zu\n", r.lengthBefore, r.lengthAfter,
                m.faceCount(), r.refinement.faceCount());
}

TEST(BoundarySmoothing, CarriesValuesAndTurnsOff)
{
    Mesh m = tube();
    const std::vector<int> chart = halves(m, true);
    m.faceAttr.scalar.resize(m.faceCount());
    for (std::size_t f = 0; f < m.faceCount(); ++f) m.faceAttr.scalar[f] = static_cast<double>(f);
    m.vertexAttr.scalar.resize(m.vertexCount());
    for (std::size_t v = 0; v < m.vertexCount(); ++v) m.vertexAttr.scalar[v] = m.vertices[v].z();
    core::NullProgress progress;
    const BoundarySmoothingResult r = cam::smoothBoundaries(m, chart, {}, BoundarySmoothingParams{}, progress);
    const Mesh refined = cam::refineMesh(r.refinement, m);
    refined.validate("refined");
    for (std::size_t g = 0; g < refined.faceCount(); ++g)
        EXPECT_EQ(refined.faceAttr.scalar[g], static_cast<double>(r.refinement.faceParent[g]));
    // A linear vertex field (z) interpolates exactly at the new vertices.
    for (std::size_t v = 0; v < refined.vertexCount(); ++v)
        EXPECT_NEAR(refined.vertexAttr.scalar[v], refined.vertices[v].z(), 1e-12);
    const std::vector<std::uint32_t> top = {static_cast<std::uint32_t>(2 * kRows * kSegments)};
    const auto list = cam::refineFaceList(r.refinement, top);
    ASSERT_FALSE(list.empty());
    for (const auto g : list) EXPECT_EQ(r.refinement.faceParent[g], top[0]);

    BoundarySmoothingParams off;
    off.enabled = false;
    const BoundarySmoothingResult id = cam::smoothBoundaries(m, chart, {}, off, progress);
    EXPECT_EQ(cam::refineMesh(id.refinement, m), m);
    EXPECT_EQ(id.faceChart, chart);
    EXPECT_EQ(id.lengthAfter, id.lengthBefore);
}

TEST(BoundarySmoothing, RejectsBadInput)
{
    const Mesh m = tube();
    const std::vector<int> chart = halves(m, true);
    core::NullProgress progress;
    BoundarySmoothingParams p;
    p.iterations = -1;
    EXPECT_THROW(cam::smoothBoundaries(m, chart, {}, p, progress), core::UsageError);
    p = {};
    p.minSplit = 0.6;
    EXPECT_THROW(cam::smoothBoundaries(m, chart, {}, p, progress), core::UsageError);
    const std::vector<int> shortChart(chart.begin(), chart.end() - 1);
    EXPECT_THROW(cam::smoothBoundaries(m, shortChart, {}, {}, progress), core::InputError);
    std::vector<int> negative = chart;
    negative[3] = -2;
    EXPECT_THROW(cam::smoothBoundaries(m, negative, {}, {}, progress), core::InputError);
    Mesh quad;
    for (int i = 0; i < 4; ++i) quad.addVertex(Vec3(i & 1, i >> 1, 0));
    quad.addQuad(0, 1, 3, 2);
    EXPECT_THROW(cam::smoothBoundaries(quad, std::vector<int>{0}, {}, {}, progress), core::InputError);
    const cam::MeshRefinement r = cam::MeshRefinement::identity(m);
    EXPECT_THROW(cam::refineMesh(r, quad), core::InputError);
    EXPECT_TRUE(cam::boundarySmoothingParamTable().contains("boundary-smoothing"));
}

TEST(BoundarySmoothing, SharedModelKitten)
{
    FRESA_REQUIRE_SHARED_MESHES(dir);
    const Mesh m = core::readMesh(dir / "kitten.obj");
    const cam::RayScene scene(m);
    core::NullProgress progress;
    cam::AxisParams ap;
    ap.candidates = 50;
    const cam::AxisResult axis = cam::findBestAxis(m, scene, ap, progress);
    cam::VisibilityParams vp;
    vp.sideDirections = 36;
    const cam::Visibility vis = cam::computeVisibility(m, scene, axis.axis, vp, progress);
    const auto saliency = cam::computeSaliency(m, cam::SaliencyParams{}, progress).face;
    const cam::Segmentation seg = cam::segment(m, vis, axis, saliency, cam::SegmentParams{}, progress);
    const cam::ChartRule rule = cam::visibleChartRule(seg, vis);
    const BoundarySmoothingResult r = cam::smoothBoundaries(m, seg.faceChart, rule, BoundarySmoothingParams{}, progress);
    expectInvariants(m, seg.faceChart, r, rule);
    EXPECT_LT(r.lengthAfter, r.lengthBefore);
    EXPECT_GT(r.refinement.faceCount(), m.faceCount());
    EXPECT_LT(r.refinement.faceCount(), 2 * m.faceCount());
    std::printf("kitten: %zu charts, boundary %.2f -> %.2f mm, faces %zu -> %zu, %zu kept whole, %d rounds\n",
                seg.charts.size(), r.lengthBefore, r.lengthAfter, m.faceCount(), r.refinement.faceCount(), r.keptFaces,
                r.rounds);
}

} // namespace
