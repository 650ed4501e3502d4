// Tests of composer's boundary stitching (seed 4.2.4): chains, eq. 4.8, a known cylinder case and the two-tube replace.
// SPDX-License-Identifier: GPL-3.0-or-later
#include "blend_input_support.hpp"
#include "fresa/composer/stitch.hpp"
#include "fresa/core/error.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <map>
#include <numbers>
#include <optional>

using namespace fresa;
using composer::BlendInput;
using composer::FaceClass;

namespace {

/// A small deterministic generator (the standard distributions are implementation-defined).
struct Lcg {
    std::uint64_t s;
    double next()
    {
        s = s * 6364136223846793005ULL + 1442695040888963407ULL;
        return double(s >> 11) / double(1ULL << 53);
    }
};

/// Brute force of weighted isotonic regression: every split of 0..n-1 into consecutive
/// blocks, each at its weighted mean; the best non-decreasing one is the optimum.
std::vector<double> bruteIsotonic(const std::vector<double>& y, const std::vector<double>& w)
{
    const std::size_t n = y.size();
    std::vector<double> best;
    double bestE = 1e300;
    for (std::uint32_t cuts = 0; cuts < (1u << (n - 1)); ++cuts) {
        std::vector<double> x(n);
        std::size_t b = 0;
        for (std::size_t i = 0; i < n; ++i) {
            if (i + 1 == n || (cuts >> i) & 1u) {
                double s = 0, sw = 0;
                for (std::size_t j = b; j <= i; ++j) s += w[j] * y[j], sw += w[j];
                for (std::size_t j = b; j <= i; ++j) x[j] = s / sw;
                b = i + 1;
            }
        }
        bool ok = true;
        for (std::size_t i = 0; i + 1 < n; ++i) ok = ok && x[i] <= x[i + 1] + 1e-15;
        if (!ok) continue;
        double e = 0;
        for (std::size_t i = 0; i < n; ++i) e += w[i] * (x[i] - y[i]) * (x[i] - y[i]);
        if (e < bestE) bestE = e, best = x;
    }
    return best;
}

double energy48(const std::vector<double>& t, const std::vector<double>& d, const std::vector<double>& r, double alpha)
{
    double e = 0;
    for (std::size_t i = 0; i < t.size(); ++i)
        e += alpha * (t[i] - d[i]) * (t[i] - d[i]) + (1 - alpha) * (t[i] - r[i]) * (t[i] - r[i]);
    return e;
}

struct EdgeStats {
    std::size_t border = 0, nonManifold = 0, misoriented = 0;
};
/// Edges by use: border (1 face), non-manifold (> 2), misoriented (2 faces, same direction).
EdgeStats edgeStats(const core::Mesh& m, std::vector<std::pair<core::Index, core::Index>>* borderEdges = nullptr)
{
    std::map<std::pair<core::Index, core::Index>, std::vector<int>> uses; // +1: lo -> hi
    for (std::size_t f = 0; f < m.faceCount(); ++f) {
        const auto idx = m.face(f);
        for (std::size_t k = 0; k < idx.size(); ++k) {
            const core::Index a = idx[k], b = idx[(k + 1) % idx.size()];
            uses[{std::min(a, b), std::max(a, b)}].push_back(a < b ? 1 : -1);
        }
    }
    EdgeStats s;
    for (const auto& [e, u] : uses) {
        if (u.size() == 1) {
            ++s.border;
            if (borderEdges) borderEdges->push_back(e);
        }
        if (u.size() > 2) ++s.nonManifold;
        if (u.size() == 2 && u[0] == u[1]) ++s.misoriented;
    }
    return s;
}

constexpr int kSegments = 24;
constexpr int kRings = 31;

/// The open quad tube of test_blend_field.cpp: radius r along z in [0, 30], a ring per unit,
/// select s(z), faces classed by their mean select value.
template <class Select> BlendInput tube(double r, Select s, int rings = kRings, bool bottomCap = false)
{
    BlendInput in;
    for (int i = 0; i < rings; ++i)
        for (int k = 0; k < kSegments; ++k) {
            const double phi = 2 * std::numbers::pi * k / kSegments;
            in.mesh.addVertex({r * std::cos(phi), r * std::sin(phi), double(i)});
        }
    auto v = [](int ring, int k) { return static_cast<core::Index>(ring * kSegments + (k % kSegments)); };
    for (int b = 0; b + 1 < rings; ++b)
        for (int k = 0; k < kSegments; ++k) in.mesh.addQuad(v(b, k), v(b, k + 1), v(b + 1, k + 1), v(b + 1, k));
    if (bottomCap) {
        const core::Index c = in.mesh.addVertex({0, 0, 0});
        for (int k = 0; k < kSegments; ++k) in.mesh.addTriangle(c, v(0, k + 1), v(0, k));
    }
    composer_test::selectByHeight(in, s);
    return in;
}

double ramp(double z0, double z1, double z)
{
    return std::clamp((z - z0) / (z1 - z0), 0.0, 1.0);
}

/// Preserved faces unchanged bit for bit: same corners (through sourceVertex) and positions.
void expectPreservedExact(const composer::StitchedMesh& s, std::span<const BlendInput> inputs)
{
    std::size_t expected = 0;
    for (const auto& in : inputs)
        for (auto c : in.faceClass) expected += c == FaceClass::Preserved;
    ASSERT_EQ(s.preservedFaces, expected);
    for (std::size_t f = 0; f < s.preservedFaces; ++f) {
        const auto& in = inputs[std::size_t(s.faceInput[f])];
        const auto src = in.mesh.face(std::size_t(s.sourceFace[f]));
        const auto dst = s.mesh.face(f);
        ASSERT_EQ(src.size(), dst.size());
        for (std::size_t k = 0; k < src.size(); ++k) {
            ASSERT_EQ(s.vertexInput[dst[k]], s.faceInput[f]);
            ASSERT_EQ(std::uint32_t(s.sourceVertex[dst[k]]), src[k]);
            ASSERT_TRUE(s.mesh.vertices[dst[k]] == in.mesh.vertices[src[k]]); // exact
        }
    }
    for (std::size_t f = s.preservedFaces; f < s.mesh.faceCount(); ++f) EXPECT_EQ(s.faceInput[f], -1);
}

} // namespace

TEST(Stitch, IsotonicRegressionMatchesBruteForce)
{
    Lcg rng{12345};
    for (int trial = 0; trial < 300; ++trial) {
        const std::size_t n = 1 + std::size_t(rng.next() * 8);
        std::vector<double> y(n), w(n);
        for (std::size_t i = 0; i < n; ++i) y[i] = rng.next() * 10 - 5, w[i] = 0.1 + rng.next() * 3;
        const auto x = composer::isotonicRegression(y, w);
        const auto b = bruteIsotonic(y, w);
        ASSERT_EQ(x.size(), n);
        for (std::size_t i = 0; i < n; ++i) EXPECT_NEAR(x[i], b[i], 1e-9) << "trial " << trial << " i " << i;
        for (std::size_t i = 0; i + 1 < n; ++i) EXPECT_LE(x[i], x[i + 1]);
    }
    // Already sorted input is its own regression; a decreasing one pools to its mean.
    const std::vector<double> up{1, 2, 3}, down{3, 2, 1};
    EXPECT_EQ(composer::isotonicRegression(up), up);
    for (double v : composer::isotonicRegression(down)) EXPECT_DOUBLE_EQ(v, 2.0);
    EXPECT_THROW(composer::isotonicRegression(up, std::vector<double>{1, 0, 1}), core::UsageError);
}

TEST(Stitch, Eq48IsSolvedExactlyWithAStrictGap)
{
    Lcg rng{777};
    for (int trial = 0; trial < 200; ++trial) {
        const std::size_t n = 2 + std::size_t(rng.next() * 7);
        std::vector<double> d(n), r(n);
        for (std::size_t i = 0; i < n; ++i) d[i] = rng.next() * 4, r[i] = double(i) * 0.5 + rng.next() * 0.2;
        const double alpha = trial % 3 == 0 ? 0.9 : rng.next();
        const double gap = trial % 2 ? 0.05 : 0.0;
        const auto t = composer::solveStitchParameterisation(d, r, alpha, gap);
        ASSERT_EQ(t.size(), n);
        for (std::size_t i = 0; i + 1 < n; ++i) EXPECT_GE(t[i + 1] - t[i], gap - 1e-12);
        // Brute force of the gap-shifted problem with unit weights.
        std::vector<double> c(n), ones(n, 1.0);
        for (std::size_t i = 0; i < n; ++i) c[i] = alpha * d[i] + (1 - alpha) * r[i] - double(i) * gap;
        const auto u = bruteIsotonic(c, ones);
        for (std::size_t i = 0; i < n; ++i) EXPECT_NEAR(t[i], u[i] + double(i) * gap, 1e-9);
        // No feasible perturbation lowers the energy.
        const double e = energy48(t, d, r, alpha);
        for (int k = 0; k < 20; ++k) {
            std::vector<double> p = t;
            for (double& x : p) x += (rng.next() - 0.5) * 0.2;
            bool ok = true;
            for (std::size_t i = 0; i + 1 < n; ++i) ok = ok && p[i + 1] - p[i] >= gap;
            if (ok) {
                EXPECT_GE(energy48(p, d, r, alpha), e - 1e-12);
            }
        }
    }
    EXPECT_THROW(composer::solveStitchParameterisation(std::vector<double>{1}, std::vector<double>{1}, 1.5, 0),
                 core::UsageError);
}

TEST(Stitch, BorderChainsOfATubeAndOfAGridHalf)
{
    // The open tube: two loops of 24; the first starts at the lowest edge, the bottom ring's
    // 0 -> 1, in the direction of its quad (v(0,k), v(0,k+1), ...).
    const BlendInput t = tube(
        1.0, [](double z) { return z <= 5 ? 1.0 : 0.5; }, 11);
    const auto loops = composer::borderChains(t.mesh);
    ASSERT_EQ(loops.size(), 2u);
    for (const auto& l : loops) {
        EXPECT_TRUE(l.closed);
        EXPECT_EQ(l.vertices.size(), std::size_t(kSegments));
    }
    EXPECT_EQ(loops[0].vertices[0], 0u);
    EXPECT_EQ(loops[0].vertices[1], 1u); // quad (v0, v1, ...): bottom edge 0 -> 1
    // Cut borders: the ring z = 5 only (z = 0 is a border of the model).
    const auto cut = composer::cutBorderChains(t.mesh, t.faceClass);
    ASSERT_EQ(cut.size(), 1u);
    EXPECT_TRUE(cut[0].closed);
    for (core::Index v : cut[0].vertices) EXPECT_EQ(t.mesh.vertices[v].z(), 5.0);
    // A 4 x 4 grid of quads with the left two columns preserved: one open chain, the middle
    // line x = 2, upwards (the direction of the preserved quads' right edges).
    core::Mesh g;
    for (int y = 0; y <= 4; ++y)
        for (int x = 0; x <= 4; ++x) g.addVertex({double(x), double(y), 0});
    std::vector<FaceClass> cls;
    for (int y = 0; y < 4; ++y)
        for (int x = 0; x < 4; ++x) {
            const auto v = [](int a, int b) { return core::Index(b * 5 + a); };
            g.addQuad(v(x, y), v(x + 1, y), v(x + 1, y + 1), v(x, y + 1));
            cls.push_back(x < 2 ? FaceClass::Preserved : FaceClass::Discarded);
        }
    const auto open = composer::cutBorderChains(g, cls);
    ASSERT_EQ(open.size(), 1u);
    EXPECT_FALSE(open[0].closed);
    ASSERT_EQ(open[0].vertices.size(), 5u);
    for (std::size_t i = 0; i < 5; ++i) EXPECT_EQ(open[0].vertices[i], core::Index(2 + 5 * i));
    EXPECT_THROW(composer::cutBorderChains(g, std::vector<FaceClass>(3)), core::InputError);
}

namespace {

/// The known case: a bottom-capped quad tube (radius 2, 24 segments) preserved up to z = 5,
/// and a blend surface that is a dense triangulated tube (radius 2, 60 segments, rotated,
/// rings every 0.3) from z = 5 + offset up to a top cap, so its only border sits a fraction
/// of an edge above the preserved border.
struct KnownCase {
    BlendInput input;
    composer::BlendSurface blend;
    std::size_t bandRingVertices = 60;
};
KnownCase knownCase(double offset)
{
    KnownCase c;
    c.input = tube(
        2.0, [](double z) { return z <= 5 ? 1.0 : 0.5; }, 11, true);
    core::Mesh& s = c.blend.surface;
    const int n = 60, rings = 16;
    for (int i = 0; i < rings; ++i)
        for (int k = 0; k < n; ++k) {
            const double phi = 2 * std::numbers::pi * (k + 0.37) / n;
            const double z = 5.0 + offset + 0.3 * i + (i == 0 ? 0.05 * std::sin(5 * phi) : 0.0);
            s.addVertex({2.0 * std::cos(phi), 2.0 * std::sin(phi), z});
        }
    auto v = [&](int ring, int k) { return static_cast<core::Index>(ring * n + (k % n)); };
    for (int b = 0; b + 1 < rings; ++b)
        for (int k = 0; k < n; ++k) {
            s.addTriangle(v(b, k), v(b, k + 1), v(b + 1, k + 1));
            s.addTriangle(v(b, k), v(b + 1, k + 1), v(b + 1, k));
        }
    const core::Index top = s.addVertex({0, 0, 5.0 + offset + 0.3 * (rings - 1)});
    for (int k = 0; k < n; ++k) s.addTriangle(top, v(rings - 1, k), v(rings - 1, k + 1));
    return c;
}

} // namespace

TEST(Stitch, DenseBandOnACylinderClosesExactly)
{
    core::NullProgress progress;
    const KnownCase c = knownCase(0.3);
    const std::vector<BlendInput> inputs{c.input};
    const auto s = composer::stitchBoundaries(inputs, c.blend, {}, progress);
    const auto& st = s.statistics;
    EXPECT_EQ(st.preservedChains, 1u);
    EXPECT_EQ(st.surfaceLoops, 1u);
    EXPECT_EQ(st.pairs, 1u);
    EXPECT_EQ(st.regularisedFaces, 0u); // a regular band: the opening keeps it
    EXPECT_EQ(st.discardedFaces, 0u);
    EXPECT_EQ(st.splits, std::size_t(kSegments));
    EXPECT_EQ(st.unresolved, 0u);
    // Every old border vertex of the band left the border: collapsed or closed by an ear.
    EXPECT_EQ(st.collapses + st.holeFillTriangles, c.bandRingVertices);
    EXPECT_LT(st.worstPairDistance, 0.5);
    // The joined mesh is a closed, consistently oriented 2-manifold.
    const auto es = edgeStats(s.mesh);
    EXPECT_EQ(es.border, 0u);
    EXPECT_EQ(es.nonManifold, 0u);
    EXPECT_EQ(es.misoriented, 0u);
    expectPreservedExact(s, inputs);
    // New vertices: the band's minus the collapsed ones; all from the surface.
    const std::size_t preservedVertices = 6 * kSegments + 1;
    ASSERT_EQ(s.mesh.vertexCount(), preservedVertices + c.blend.surface.vertexCount() - st.collapses);
    for (std::size_t v = preservedVertices; v < s.mesh.vertexCount(); ++v) {
        EXPECT_EQ(s.vertexInput[v], -1);
        EXPECT_GE(s.surfaceVertex[v], 0);
        EXPECT_GT(s.mesh.vertices[v].z(), 5.0);
    }
    // Every stitched triangle touching the seam uses preserved ring vertices (z = 5) there.
    std::size_t seamTriangles = 0;
    for (std::size_t f = s.preservedFaces; f < s.mesh.faceCount(); ++f)
        for (core::Index v : s.mesh.face(f))
            if (s.vertexInput[v] == 0) {
                EXPECT_EQ(s.mesh.vertices[v].z(), 5.0);
                ++seamTriangles;
                break;
            }
    EXPECT_GE(seamTriangles, std::size_t(kSegments));
    // Stitched triangles face outwards (no flip after the collapses and smoothing).
    for (std::size_t f = s.preservedFaces; f < s.mesh.faceCount(); ++f) {
        const auto idx = s.mesh.face(f);
        core::Vec3 c3 = (s.mesh.vertices[idx[0]] + s.mesh.vertices[idx[1]] + s.mesh.vertices[idx[2]]) / 3.0;
        if (c3.z() > 9.2) continue; // the top cap faces up
        c3.z() = 0;
        EXPECT_GT(s.mesh.faceVectorArea(f).dot(c3), 0.0) << "face " << f;
    }
}

TEST(Stitch, ReversedBandIsNotPaired)
{
    // The band with its faces reversed runs the same way as the preserved border: stitching
    // it would misorient the seam, so it is refused and discarded as an unpaired component.
    KnownCase c = knownCase(0.3);
    core::Mesh flipped;
    flipped.vertices = c.blend.surface.vertices;
    for (std::size_t f = 0; f < c.blend.surface.faceCount(); ++f) {
        std::vector<core::Index> idx(c.blend.surface.face(f).begin(), c.blend.surface.face(f).end());
        std::reverse(idx.begin(), idx.end());
        flipped.addFace(idx);
    }
    c.blend.surface = flipped;
    core::NullProgress progress;
    const std::vector<BlendInput> inputs{c.input};
    const auto s = composer::stitchBoundaries(inputs, c.blend, {}, progress);
    EXPECT_EQ(s.statistics.pairs, 0u);
    EXPECT_EQ(s.statistics.incompatiblePairs, 1u);
    EXPECT_EQ(s.statistics.discardedFaces, c.blend.surface.faceCount());
    EXPECT_EQ(s.mesh.faceCount(), s.preservedFaces);
    EXPECT_EQ(edgeStats(s.mesh).border, std::size_t(kSegments));
    expectPreservedExact(s, inputs);
}

TEST(Stitch, OpenChainStitchesOnlyItsStretch)
{
    // A 4 x 4 unit grid in z = 0 whose left half is preserved: e_p is the open line x = 2,
    // y = 0..4. The blend surface is a denser triangulated grid over x in [2.15, 4]; its
    // border loop meets e_p only along its left side.
    BlendInput in;
    auto gv = [](int a, int b) { return core::Index(b * 5 + a); };
    for (int y = 0; y <= 4; ++y)
        for (int x = 0; x <= 4; ++x) in.mesh.addVertex({double(x), double(y), 0});
    for (int y = 0; y < 4; ++y)
        for (int x = 0; x < 4; ++x) {
            in.mesh.addQuad(gv(x, y), gv(x + 1, y), gv(x + 1, y + 1), gv(x, y + 1));
            in.faceClass.push_back(x < 2 ? FaceClass::Preserved : FaceClass::Blended);
        }
    in.select.assign(in.mesh.vertexCount(), 1.0);
    composer::BlendSurface blend;
    const int nx = 8, ny = 16;
    for (int j = 0; j <= ny; ++j)
        for (int i = 0; i <= nx; ++i) blend.surface.addVertex({2.15 + 1.85 * i / nx, 4.0 * j / ny, 0});
    auto bv = [&](int i, int j) { return core::Index(j * (nx + 1) + i); };
    for (int j = 0; j < ny; ++j)
        for (int i = 0; i < nx; ++i) {
            blend.surface.addTriangle(bv(i, j), bv(i + 1, j), bv(i + 1, j + 1));
            blend.surface.addTriangle(bv(i, j), bv(i + 1, j + 1), bv(i, j + 1));
        }
    core::NullProgress progress;
    const std::vector<BlendInput> inputs{in};
    const auto s = composer::stitchBoundaries(inputs, blend, {}, progress);
    const auto& st = s.statistics;
    EXPECT_EQ(st.preservedChains, 1u);
    EXPECT_EQ(st.pairs, 1u);
    EXPECT_EQ(st.splits, 5u);
    EXPECT_EQ(st.unresolved, 0u);
    // The left column of the band (17 vertices) left the border, but for the corner (2.15, 0)
    // before e_p's first vertex, which stays in the gap.
    EXPECT_EQ(st.collapses + st.holeFillTriangles, std::size_t(ny));
    std::vector<std::pair<core::Index, core::Index>> border;
    const auto es = edgeStats(s.mesh, &border);
    EXPECT_EQ(es.nonManifold, 0u);
    EXPECT_EQ(es.misoriented, 0u);
    // One border loop, the outline of the square: no border vertex strictly inside it.
    for (const auto& [a, b] : border)
        for (core::Index v : {a, b}) {
            const auto& p = s.mesh.vertices[v];
            EXPECT_TRUE(p.x() == 0 || p.x() == 4 || p.y() == 0 || p.y() == 4) << p.transpose();
        }
    const auto loops = composer::borderChains(s.mesh);
    ASSERT_EQ(loops.size(), 1u);
    EXPECT_TRUE(loops[0].closed);
    // The seam's inner vertices are the preserved ones and are no longer on a border.
    for (int y = 1; y <= 3; ++y)
        for (core::Index v : loops[0].vertices)
            EXPECT_FALSE(s.vertexInput[v] == 0 && s.sourceVertex[v] == int(gv(2, y)));
    for (const auto& p : s.mesh.vertices) EXPECT_EQ(p.z(), 0.0);
    expectPreservedExact(s, inputs);
}

namespace {

struct TubeReplace {
    std::vector<BlendInput> inputs;
    composer::BlendSurface blend;
};
const TubeReplace& tubeReplace()
{
    static const TubeReplace r = [] {
        core::NullProgress progress;
        TubeReplace t;
        const composer::BlendField field({tube(2.0, [](double z) { return 1.0 - ramp(8, 12, z); }),
                                          tube(2.5, [](double z) { return ramp(8, 12, z); })},
                                         composer::Operation::Replace, {}, progress);
        t.inputs = field.inputs();
        t.blend = composer::extractBlendSurface(field, progress);
        return t;
    }();
    return r;
}

} // namespace

TEST(Stitch, TwoTubeReplaceJoinsIntoOneManifold)
{
    const TubeReplace& r = tubeReplace();
    core::NullProgress progress;
    const auto s = composer::stitchBoundaries(r.inputs, r.blend, {}, progress);
    const auto& st = s.statistics;
    EXPECT_EQ(st.preservedChains, 2u);
    EXPECT_EQ(st.pairs, 2u);
    EXPECT_EQ(st.splits, std::size_t(2 * kSegments));
    EXPECT_EQ(st.unresolved, 0u);
    // No border left between the preserved and the new surface: the only borders are the
    // tubes' original ends z = 0 (receiver) and z = 30 (donor).
    std::vector<std::pair<core::Index, core::Index>> border;
    const auto es = edgeStats(s.mesh, &border);
    EXPECT_EQ(es.nonManifold, 0u);
    EXPECT_EQ(es.misoriented, 0u);
    EXPECT_EQ(es.border, std::size_t(2 * kSegments));
    for (const auto& [a, b] : border)
        for (core::Index v : {a, b}) {
            ASSERT_GE(s.vertexInput[v], 0);
            const double z = s.mesh.vertices[v].z();
            EXPECT_TRUE((s.vertexInput[v] == 0 && z == 0.0) || (s.vertexInput[v] == 1 && z == 30.0)) << z;
        }
    expectPreservedExact(s, r.inputs);
    // The new surface spans the blend region between the two preserved borders.
    for (std::size_t v = 0; v < s.mesh.vertexCount(); ++v) {
        if (s.vertexInput[v] >= 0) continue;
        const auto& p = s.mesh.vertices[v];
        EXPECT_GT(p.z(), 7.5);
        EXPECT_LT(p.z(), 12.5);
        EXPECT_NEAR(std::hypot(p.x(), p.y()), 2.25, 0.4);
        EXPECT_GE(s.surfaceVertex[v], 0);
    }
    // Same input, same output, bit for bit.
    const auto again = composer::stitchBoundaries(r.inputs, r.blend, {}, progress);
    EXPECT_TRUE(again.mesh == s.mesh);
    EXPECT_EQ(again.surfaceVertex, s.surfaceVertex);
}

TEST(Stitch, RejectsBadInputsAndCancels)
{
    const KnownCase c = knownCase(0.3);
    core::NullProgress progress;
    composer::StitchParams bad;
    bad.alpha = 1.5;
    EXPECT_THROW(composer::stitchBoundaries(std::vector<BlendInput>{c.input}, c.blend, bad, progress),
                 core::UsageError);
    BlendInput wrong = c.input;
    wrong.faceClass.pop_back();
    EXPECT_THROW(composer::stitchBoundaries(std::vector<BlendInput>{wrong}, c.blend, {}, progress), core::InputError);
    core::NullProgress cancelled;
    cancelled.requestCancel();
    EXPECT_THROW(composer::stitchBoundaries(std::vector<BlendInput>{c.input}, c.blend, {}, cancelled), core::Cancelled);
    EXPECT_TRUE(composer::stitchParamTable().contains("stitch-alpha"));
}
