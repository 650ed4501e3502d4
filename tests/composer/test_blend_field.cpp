// Tests of composer::BlendField (seed 4.2.3: signed fields, select-value fields, blending, isosurface) on tubes and cylinders.
// SPDX-License-Identifier: GPL-3.0-or-later
#include "blend_input_support.hpp"
#include "fresa/composer/blend_field.hpp"
#include "fresa/core/error.hpp"

#include "test_shapes.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <numbers>

using namespace fresa;
using composer::BlendField;
using composer::BlendFieldParams;
using composer::BlendInput;
using composer::FaceClass;
using composer::Operation;

namespace {

constexpr int kSegments = 24;
constexpr int kRings = 31;  // rings at z = 0, 1, ..., 30

/// Open quad tube of radius r along z in [0, 30], one ring per unit, with select value
/// s(z) per vertex and face classes by the seed's rule (mean 1: preserved, 0: discarded).
template <class Select>
BlendInput tube(double r, Select s)
{
    BlendInput in;
    for (int i = 0; i < kRings; ++i)
        for (int k = 0; k < kSegments; ++k) {
            const double phi = 2 * std::numbers::pi * k / kSegments;
            in.mesh.addVertex({r * std::cos(phi), r * std::sin(phi), double(i)});
        }
    auto v = [](int ring, int k) { return static_cast<core::Index>(ring * kSegments + (k % kSegments)); };
    for (int b = 0; b + 1 < kRings; ++b)
        for (int k = 0; k < kSegments; ++k) in.mesh.addQuad(v(b, k), v(b, k + 1), v(b + 1, k + 1), v(b + 1, k));
    composer_test::selectByHeight(in, s);
    return in;
}

double ramp(double z0, double z1, double z) { return std::clamp((z - z0) / (z1 - z0), 0.0, 1.0); }
double radius(const core::Vec3& p) { return std::hypot(p.x(), p.y()); }

/// Edges used by other than exactly two faces (0 for a closed 2-manifold surface).
std::size_t openEdges(const core::Mesh& m)
{
    std::map<std::pair<core::Index, core::Index>, int> uses;
    for (std::size_t f = 0; f < m.faceCount(); ++f) {
        const auto idx = m.face(f);
        for (std::size_t k = 0; k < idx.size(); ++k) {
            const core::Index a = idx[k], b = idx[(k + 1) % idx.size()];
            ++uses[{std::min(a, b), std::max(a, b)}];
        }
    }
    std::size_t bad = 0;
    for (const auto& [e, n] : uses) bad += n != 2;
    return bad;
}

/// Border edges (used by one face) grouped into loops by shared vertices: the number of loops.
std::vector<std::vector<core::Index>> borderLoops(const core::Mesh& m)
{
    std::map<std::pair<core::Index, core::Index>, int> uses;
    for (std::size_t f = 0; f < m.faceCount(); ++f) {
        const auto idx = m.face(f);
        for (std::size_t k = 0; k < idx.size(); ++k) {
            const core::Index a = idx[k], b = idx[(k + 1) % idx.size()];
            ++uses[{std::min(a, b), std::max(a, b)}];
        }
    }
    std::vector<core::Index> parent(m.vertexCount());
    for (std::size_t i = 0; i < parent.size(); ++i) parent[i] = core::Index(i);
    auto find = [&](core::Index x) {
        while (parent[x] != x) x = parent[x] = parent[parent[x]];
        return x;
    };
    std::vector<std::uint8_t> onBorder(m.vertexCount(), 0);
    for (const auto& [e, n] : uses)
        if (n == 1) {
            onBorder[e.first] = onBorder[e.second] = 1;
            parent[find(e.first)] = find(e.second);
        }
    std::map<core::Index, std::vector<core::Index>> groups;
    for (std::size_t v = 0; v < onBorder.size(); ++v)
        if (onBorder[v]) groups[find(core::Index(v))].push_back(core::Index(v));
    std::vector<std::vector<core::Index>> out;
    for (auto& [r, g] : groups) out.push_back(g);
    return out;
}

/// Signed volume (divergence theorem), counter-clockwise faces seen from outside.
double volume(const core::Mesh& m)
{
    double v = 0;
    for (const auto& t : m.triangles())
        v += m.vertices[t[0]].dot(m.vertices[t[1]].cross(m.vertices[t[2]])) / 6.0;
    return v;
}

/// Exact signed distance to a capped cylinder of radius r about the axis through c along the
/// unit vector a, axial extent [0, len] from c.
double cylinderDistance(const core::Vec3& p, const core::Vec3& c, const core::Vec3& a, double r, double len)
{
    const core::Vec3 d = p - c;
    const double h = d.dot(a);
    const double q0 = (d - h * a).norm() - r, q1 = std::abs(h - 0.5 * len) - 0.5 * len;
    return std::min(std::max(q0, q1), 0.0) + std::hypot(std::max(q0, 0.0), std::max(q1, 0.0));
}

/// The blend of two coaxial tubes: receiver radius 2 kept below z = 8 (remove), donor radius
/// 2.5 kept above z = 12 (detach); select values linear in between.
std::vector<BlendInput> coaxialReplace()
{
    return {tube(2.0, [](double z) { return 1.0 - ramp(8, 12, z); }), tube(2.5, [](double z) { return ramp(8, 12, z); })};
}

} // namespace

TEST(BlendField, PolygonWeightsSplitQuadsAtTheBarycentre)
{
    core::Mesh m;
    m.addVertex({0, 0, 0});
    m.addVertex({1, 0, 0});
    m.addVertex({1, 1, 0});
    m.addVertex({0, 1, 0});
    m.addQuad(0, 1, 2, 3);
    m.addTriangle(0, 1, 2);
    std::vector<double> w;
    core::Vec3 q;
    // Fig. 4.15c: (0.5, 0.25) lies in triangle (centre, v0, v1) with coordinates (1/2, 1/4, 1/4).
    EXPECT_NEAR(composer::polygonWeights(m, 0, {0.5, 0.25, 3.0}, w, &q), 3.0, 1e-12);
    ASSERT_EQ(w.size(), 4u);
    EXPECT_NEAR(w[0], 0.375, 1e-12);
    EXPECT_NEAR(w[1], 0.375, 1e-12);
    EXPECT_NEAR(w[2], 0.125, 1e-12);
    EXPECT_NEAR(w[3], 0.125, 1e-12);
    EXPECT_LE((q - core::Vec3(0.5, 0.25, 0)).norm(), 1e-12);
    composer::polygonWeights(m, 0, {0.5, 0.5, -1}, w);
    for (double x : w) EXPECT_NEAR(x, 0.25, 1e-12);
    // Outside the polygon: the closest point is on its border (corner 2).
    EXPECT_NEAR(composer::polygonWeights(m, 0, {2, 2, 0}, w), std::sqrt(2.0), 1e-12);
    EXPECT_NEAR(w[2], 1.0, 1e-12);
    // A triangle by its own barycentric coordinates.
    composer::polygonWeights(m, 1, {0.75, 0.25, 1}, w);
    ASSERT_EQ(w.size(), 3u);
    EXPECT_NEAR(w[0], 0.25, 1e-12);
    EXPECT_NEAR(w[1], 0.5, 1e-12);
    EXPECT_NEAR(w[2], 0.25, 1e-12);
}

TEST(BlendField, FieldFacesAreTheBlendedOnesPlusARingOfPreserved)
{
    const BlendInput in = tube(2.0, [](double z) { return ramp(8, 12, z); });
    // Replace: blended bands 8..11; a ring of radius 3.5 along the tube adds bands 12..15
    // (a band is in when one of its vertices is within 3.5 of the border ring z = 12).
    const auto replace = composer::fieldFaces(in, Operation::Replace, 3.5);
    ASSERT_EQ(replace.size(), std::size_t(8 * kSegments));
    EXPECT_EQ(replace.front(), 8u * kSegments);
    EXPECT_EQ(replace.back(), 16u * kSegments - 1);
    // Detach (closing): only the faces touching a vertex with 0.5 < s < 1 (z = 11), bands 10
    // and 11, plus the same ring.
    const auto detach = composer::fieldFaces(in, Operation::Detach, 3.5);
    ASSERT_EQ(detach.size(), std::size_t(6 * kSegments));
    EXPECT_EQ(detach.front(), 10u * kSegments);
    EXPECT_EQ(composer::fieldFaces(in, Operation::Replace, 0.0).size(), std::size_t(4 * kSegments));
}

TEST(BlendField, DetachClosesTheTubeAtTheCut)
{
    core::NullProgress progress;
    BlendField field({tube(2.0, [](double z) { return ramp(8, 12, z); })}, Operation::Detach, {}, progress);
    const auto st = field.statistics();
    // Seed 4.2.7: 0.7 x the average edge (quads of 1 x 2 sin(pi/24) * 2).
    const double edge = 0.5 * (1.0 + 4.0 * std::sin(std::numbers::pi / kSegments));
    EXPECT_NEAR(st.voxelSize, 0.7 * edge, 1e-12);
    const double h = st.voxelSize;
    const auto out = composer::extractBlendSurface(field, progress);
    // The whole isosurface is closed: a capped tube from the cut up to the ring's end.
    EXPECT_EQ(openEdges(out.closed), 0u);
    double zmin = 1e9, zmax = -1e9, worst = 0;
    for (const auto& p : out.closed.vertices) {
        zmin = std::min(zmin, p.z());
        zmax = std::max(zmax, p.z());
        if (p.z() > 11.5 && p.z() < 18) worst = std::max(worst, std::abs(radius(p) - 2.0));
    }
    EXPECT_LT(worst, 0.5 * h) << "wall off the tube";
    EXPECT_GT(zmin, 9.0);
    EXPECT_LT(zmin, 11.0);  // closed near z = 10, where the field faces end
    // The blend region: the cap and the wall up to the preserved border z = 12, one border loop.
    ASSERT_GT(out.surface.faceCount(), 0u);
    double smax = -1e9, axis = 1e9;
    for (const auto& p : out.surface.vertices) {
        smax = std::max(smax, p.z());
        axis = std::min(axis, radius(p));
    }
    EXPECT_LT(smax, 12.0 + 1.5 * h);
    EXPECT_LT(axis, h) << "the cap reaches the axis: the tube is closed";
    const auto loops = borderLoops(out.surface);
    ASSERT_EQ(loops.size(), 1u);
    for (core::Index v : loops[0]) EXPECT_NEAR(out.surface.vertices[v].z(), 12.0, 1.5 * h);
    ASSERT_EQ(out.origins.size(), out.surface.vertexCount());
    for (std::size_t v = 0; v < out.surface.vertexCount(); ++v) {
        ASSERT_EQ(out.originInput[v], 0);
        EXPECT_NE(field.inputs()[0].faceClass[out.origins[v][0].face], FaceClass::Preserved);
    }
}

TEST(BlendField, ReplaceBlendsTheTwoRadiiByTheSelectValues)
{
    core::NullProgress progress;
    BlendField field(coaxialReplace(), Operation::Replace, {}, progress);
    const double h = field.statistics().voxelSize;
    const auto out = composer::extractBlendSurface(field, progress);
    EXPECT_EQ(openEdges(out.closed), 0u);
    // Eqs. 4.4-4.6 with S1 + S2 = 1 and parallel walls: F = S1 (r - 2) + S2 (r - 2.5), zero at
    // r = 2 + 0.5 S2, S2 = (z - 8) / 4 between z = 8 and 12; away from the blend the
    // surface is the receiver (z < 8) or the donor (z > 12).
    double worstBlend = 0, worstAway = 0;
    for (const auto& p : out.closed.vertices) {
        const double z = p.z();
        if (z > 8.2 && z < 11.8) worstBlend = std::max(worstBlend, std::abs(radius(p) - (2.0 + 0.5 * ramp(8, 12, z))));
        if ((z > 1.5 && z < 7.8) || (z > 12.2 && z < 18.5))
            worstAway = std::max(worstAway, std::abs(radius(p) - (z < 10 ? 2.0 : 2.5)));
    }
    EXPECT_LT(worstBlend, 0.25 * h);
    EXPECT_LT(worstAway, 0.25 * h);
    // Lateral area between z = 2 and 18: two cylinders and the frustum between them.
    double area = 0;
    for (std::size_t f = 0; f < out.closed.faceCount(); ++f) {
        core::Vec3 c = core::Vec3::Zero();
        for (core::Index v : out.closed.face(f)) c += out.closed.vertices[v];
        c /= double(out.closed.faceSize(f));
        if (c.z() > 2 && c.z() < 18) area += 0.5 * out.closed.faceVectorArea(f).norm();
    }
    const double pi = std::numbers::pi;
    const double expected = 2 * pi * 2.0 * 6 + 2 * pi * 2.5 * 6 + pi * (2.0 + 2.5) * std::hypot(4.0, 0.5);
    // Measured 0.972: two marching-cubes passes (re-extraction, then F) each cut the chords of
    // the curved wall, and the input is a 24-gon (0.997 of the circle's area).
    EXPECT_NEAR(area / expected, 1.0, 0.03);
    // The blend region spans the blended bands only, with one border loop at each end.
    const auto loops = borderLoops(out.surface);
    ASSERT_EQ(loops.size(), 2u);
    for (const auto& p : out.surface.vertices) {
        EXPECT_GT(p.z(), 8.0 - 1.5 * h);
        EXPECT_LT(p.z(), 12.0 + 1.5 * h);
    }
    // Origins: the receiver below the middle, the donor above, S1 + S2 = 1 on the walls.
    for (std::size_t v = 0; v < out.surface.vertexCount(); ++v) {
        const auto& o = out.origins[v];
        const double z = out.surface.vertices[v].z();
        ASSERT_GE(o[0].face, 0);
        ASSERT_GE(o[1].face, 0);
        if (z > 8.5 && z < 11.5) {
            EXPECT_NEAR(o[0].select, 1.0 - ramp(8, 12, z), 0.02);
            EXPECT_NEAR(o[1].select, ramp(8, 12, z), 0.02);
        }
    }
    // Field value: negative inside on the axis, positive outside.
    EXPECT_LT(field.value({0, 0, 10}), 0.0);
    EXPECT_GT(field.value({2.6, 0, 10}), 0.0);
}

TEST(BlendField, SameInputSameMesh)
{
    core::NullProgress progress;
    const BlendField a(coaxialReplace(), Operation::Replace, {}, progress);
    const BlendField b(coaxialReplace(), Operation::Replace, {}, progress);
    const auto ma = a.closedSurface(), mb = b.closedSurface();
    ASSERT_GT(ma.faceCount(), 0u);
    EXPECT_TRUE(ma == mb);
}

TEST(BlendField, UnionOfAnArmThroughABody)
{
    // Two closed cylinders, every face blended: the union mode (seed 4.4.2) gives the union.
    auto closedInput = [](const core::Mesh& m) {
        BlendInput in;
        in.mesh = m;
        in.select.assign(m.vertexCount(), 0.5);
        in.faceClass.assign(m.faceCount(), FaceClass::Blended);
        return in;
    };
    const int n = 64;
    core::Mesh body = test::cylinder(3.0, 10.0, n).mesh;  // along z, z in [0, 10]
    core::Mesh arm = test::cylinder(1.0, 8.0, n).mesh;    // along x after (x, y, z) -> (z, x, y)
    for (auto& p : arm.vertices) p = core::Vec3(p.z(), p.x(), p.y() + 5.0);
    BlendFieldParams params;
    params.voxelSize = 0.2;
    params.unionMode = true;
    core::NullProgress progress;
    const BlendField field({closedInput(body), closedInput(arm)}, Operation::Replace, params, progress);
    const core::Mesh s = field.closedSurface();
    EXPECT_EQ(openEdges(s), 0u);
    double worst = 0;
    for (const auto& p : s.vertices) {
        const double d = std::min(cylinderDistance(p, {0, 0, 0}, {0, 0, 1}, 3.0, 10.0),
                                  cylinderDistance(p, {0, 0, 5}, {1, 0, 0}, 1.0, 8.0));
        worst = std::max(worst, std::abs(d));
    }
    EXPECT_LT(worst, params.voxelSize);
    // Volume: the body plus the part of the arm outside it, int over the arm's disc of
    // (8 - sqrt(9 - y^2)) (Simpson), both for the inscribed polygons' area factor.
    const double pi = std::numbers::pi, polygon = n / (2 * pi) * std::sin(2 * pi / n);
    double outside = 0;
    const int m = 2000;
    for (int i = 0; i <= m; ++i) {
        const double y = -1.0 + 2.0 * i / m;
        const double f = 2 * std::sqrt(std::max(0.0, 1 - y * y)) * (8 - std::sqrt(9 - y * y));
        outside += f * (i == 0 || i == m ? 1 : i % 2 ? 4 : 2);
    }
    outside *= (2.0 / m) / 3.0;
    const double expected = polygon * (pi * 9 * 10 + outside);
    EXPECT_NEAR(volume(s) / expected, 1.0, 0.02);
}

TEST(BlendField, RejectsBadInputsAndCancels)
{
    core::NullProgress progress;
    EXPECT_THROW(BlendField(coaxialReplace(), Operation::Detach, {}, progress), core::UsageError);
    BlendFieldParams bad;
    bad.threshold = 0.2;
    EXPECT_THROW(BlendField(coaxialReplace(), Operation::Replace, bad, progress), core::UsageError);
    auto wrong = coaxialReplace();
    wrong[1].select.pop_back();
    EXPECT_THROW(BlendField(wrong, Operation::Replace, {}, progress), core::InputError);
    // Everything preserved: no field faces.
    EXPECT_THROW(BlendField({tube(2.0, [](double) { return 1.0; })}, Operation::Remove, {}, progress), core::InputError);
    // The memory guard refuses before allocating and names a voxel size that fits.
    BlendFieldParams tiny;
    tiny.voxelSize = 1e-4;
    try {
        BlendField(coaxialReplace(), Operation::Replace, tiny, progress);
        ADD_FAILURE() << "no memory refusal";
    } catch (const core::InputError& e) {
        EXPECT_NE(std::string(e.what()).find("larger voxel size"), std::string::npos) << e.what();
    }
    core::NullProgress cancelled;
    cancelled.requestCancel();
    EXPECT_THROW(BlendField(coaxialReplace(), Operation::Replace, {}, cancelled), core::Cancelled);
}
