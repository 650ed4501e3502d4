// Fresa — SkinMixer's boundary stitching: regularisation, pairing, eq. 4.8, splits, collapses, smoothing (seed 4.2.4).
//
// SPDX-License-Identifier: GPL-3.0-or-later
#include "fresa/composer/stitch.hpp"

#include "fresa/core/error.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <numeric>
#include <string>
#include <tuple>
#include <utility>

namespace fresa::composer {

using core::Index;
using core::Vec3;

const core::ParamTable<StitchParams>& stitchParamTable()
{
    static const core::ParamTable<StitchParams> table{
        {"stitch-alpha", &StitchParams::alpha, "", 0.0, 1.0,
         "alpha of eq. 4.8: weight of the deformation term D against the regularity term R (seed 4.2.4: 0.9)"},
        {"stitch-regularisation", &StitchParams::regularisationIterations, "", 0, 20,
         "erosions then dilations of the morphological opening of the blend surface's borders ([CKS00])"},
        {"stitch-chain-smoothing", &StitchParams::chainSmoothingIterations, "", 0, 1000,
         "3D Laplacian steps on the border chains before their arc-length parameterisation"},
        {"stitch-min-gap", &StitchParams::minGapFraction, "", 0.0, 0.5,
         "least step of t between consecutive chain vertices, as a fraction of e_p's length over e_q's vertex count"},
        {"stitch-pair-distance", &StitchParams::pairDistanceLimit, "", 0.0, 1e6,
         "refuse a pair whose average closest-point distance exceeds this many mean edge lengths of e_p (0: no limit)"},
        {"stitch-adaptive-iterations", &StitchParams::adaptiveIterations, "", 0, 1000,
         "steps of the first smoothing, weighted by the select value (seed 4.2.4: 5)"},
        {"stitch-adaptive-threshold", &StitchParams::adaptiveThreshold, "", 0.0, 0.999,
         "select value at or below which the first smoothing has no effect (seed 4.2.4: 0.9)"},
        {"stitch-adaptive-rings", &StitchParams::adaptiveRings, "", 1, 1000,
         "without field origins, edge rings from the border over which the first smoothing fades out"},
        {"stitch-smoothing-iterations", &StitchParams::smoothingIterations, "", 0, 1000,
         "steps of the second, plain Laplacian smoothing (seed 4.2.4: 5)"},
        {"stitch-smoothing-weight", &StitchParams::smoothingWeight, "", 0.0, 1.0,
         "weight of the second smoothing (seed 4.2.4: 0.7)"}};
    return table;
}

namespace {

constexpr Index kNone = std::numeric_limits<Index>::max();

/// Chains from directed border edges (see borderChains).
std::vector<BorderChain> traceChains(std::size_t vertexCount, std::vector<std::pair<Index, Index>> edges)
{
    std::sort(edges.begin(), edges.end());
    std::vector<std::uint32_t> start(vertexCount + 1, 0);
    for (const auto& e : edges) ++start[e.first + 1];
    for (std::size_t v = 0; v < vertexCount; ++v) start[v + 1] += start[v];
    std::vector<std::uint32_t> next(start.begin(), start.end() - 1); // lowest possibly unused edge per vertex
    std::vector<std::uint8_t> used(edges.size(), 0);
    std::vector<std::int64_t> balance(vertexCount, 0); // unused outgoing minus unused incoming
    for (const auto& e : edges) {
        ++balance[e.first];
        --balance[e.second];
    }
    auto take = [&](Index v) -> Index {
        while (next[v] < start[v + 1] && used[next[v]]) ++next[v];
        if (next[v] == start[v + 1]) return kNone;
        const std::uint32_t e = next[v]++;
        used[e] = 1;
        --balance[v];
        ++balance[edges[e].second];
        return edges[e].second;
    };
    std::vector<BorderChain> chains;
    for (Index v = 0; v < vertexCount; ++v)
        while (balance[v] > 0) {
            BorderChain c;
            c.vertices.push_back(v);
            for (Index cur = take(v); cur != kNone; cur = take(cur)) c.vertices.push_back(cur);
            chains.push_back(std::move(c));
        }
    for (std::size_t e = 0; e < edges.size(); ++e) {
        if (used[e]) continue;
        const Index first = edges[e].first;
        BorderChain c;
        c.vertices.push_back(first);
        Index cur = take(first);
        while (cur != kNone && cur != first) {
            c.vertices.push_back(cur);
            cur = take(cur);
        }
        c.closed = cur == first;
        chains.push_back(std::move(c));
    }
    return chains;
}

struct EdgeUse {
    Index lo, hi, a, b;
    bool operator<(const EdgeUse& o) const { return std::tie(lo, hi, a, b) < std::tie(o.lo, o.hi, o.a, o.b); }
};

std::vector<EdgeUse> edgeUses(const core::Mesh& mesh, std::span<const std::uint8_t> mask)
{
    std::vector<EdgeUse> uses;
    for (std::size_t f = 0; f < mesh.faceCount(); ++f) {
        if (!mask.empty() && !mask[f]) continue;
        const auto idx = mesh.face(f);
        for (std::size_t k = 0; k < idx.size(); ++k) {
            const Index a = idx[k], b = idx[(k + 1) % idx.size()];
            uses.push_back({std::min(a, b), std::max(a, b), a, b});
        }
    }
    std::sort(uses.begin(), uses.end());
    return uses;
}

/// Closest point of the polyline `pts` (closed adds the last-to-first segment) to x:
/// distance, segment index and parameter u in [0, 1] on it. Ties go to the lower segment.
struct PolylinePoint {
    double distance = std::numeric_limits<double>::infinity();
    std::size_t segment = 0;
    double u = 0.0;
};
PolylinePoint closestOnPolyline(const std::vector<Vec3>& pts, bool closed, const Vec3& x)
{
    PolylinePoint best;
    const std::size_t n = pts.size();
    if (n == 1) {
        best.distance = (x - pts[0]).norm();
        return best;
    }
    const std::size_t segments = closed ? n : n - 1;
    for (std::size_t j = 0; j < segments; ++j) {
        const Vec3& a = pts[j];
        const Vec3& b = pts[(j + 1) % n];
        const Vec3 ab = b - a;
        const double len2 = ab.squaredNorm();
        const double u = len2 > 0 ? std::clamp((x - a).dot(ab) / len2, 0.0, 1.0) : 0.0;
        const double d = (x - (a + u * ab)).norm();
        if (d < best.distance) best = {d, j, u};
    }
    return best;
}

std::vector<Vec3> smoothChain(std::vector<Vec3> pts, bool closed, int iterations)
{
    const std::size_t n = pts.size();
    if (n < 3) return pts;
    std::vector<Vec3> next(pts);
    for (int it = 0; it < iterations; ++it) {
        for (std::size_t i = 0; i < n; ++i) {
            if (!closed && (i == 0 || i + 1 == n)) continue;
            const Vec3& prev = pts[(i + n - 1) % n];
            const Vec3& succ = pts[(i + 1) % n];
            next[i] = 0.5 * pts[i] + 0.25 * (prev + succ);
        }
        pts.swap(next);
    }
    return pts;
}

/// Cumulative arc lengths (n + 1 values for a closed chain: the last is the total length).
std::vector<double> arcLengths(const std::vector<Vec3>& pts, bool closed)
{
    std::vector<double> s(1, 0.0);
    for (std::size_t i = 1; i < pts.size(); ++i) s.push_back(s.back() + (pts[i] - pts[i - 1]).norm());
    if (closed && pts.size() > 1) s.push_back(s.back() + (pts.front() - pts.back()).norm());
    return s;
}

/// The working triangle mesh of the stitching: triangles with an alive flag and per-vertex
/// incident face lists.
struct TriMesh {
    std::vector<Vec3> pos;
    std::vector<std::array<Index, 3>> tri;
    std::vector<std::uint8_t> alive;
    std::vector<std::vector<std::uint32_t>> vf;

    Index addVertex(const Vec3& p)
    {
        pos.push_back(p);
        vf.emplace_back();
        return Index(pos.size() - 1);
    }
    void addTri(Index a, Index b, Index c)
    {
        const auto f = std::uint32_t(tri.size());
        tri.push_back({a, b, c});
        alive.push_back(1);
        for (Index v : tri.back()) vf[v].push_back(f);
    }
    void kill(std::uint32_t f)
    {
        alive[f] = 0;
        for (Index v : tri[f]) {
            auto& l = vf[v];
            l.erase(std::find(l.begin(), l.end(), f));
        }
    }
    static bool has(const std::array<Index, 3>& t, Index v) { return t[0] == v || t[1] == v || t[2] == v; }
    std::vector<std::uint32_t> facesWith(Index a, Index b) const
    {
        std::vector<std::uint32_t> out;
        for (std::uint32_t f : vf[a])
            if (has(tri[f], b)) out.push_back(f);
        return out;
    }
    std::vector<Index> neighbours(Index v) const
    {
        std::vector<Index> out;
        for (std::uint32_t f : vf[v])
            for (Index w : tri[f])
                if (w != v) out.push_back(w);
        std::sort(out.begin(), out.end());
        out.erase(std::unique(out.begin(), out.end()), out.end());
        return out;
    }
    /// Does the face owning border edge {a, b} list a right before b?
    bool forward(Index a, Index b) const
    {
        const auto fs = facesWith(a, b);
        const auto& t = tri[fs.front()];
        for (int k = 0; k < 3; ++k)
            if (t[k] == a) return t[(k + 1) % 3] == b;
        return false;
    }
    /// Splits the edge {a, b} (in each of its faces) at a new vertex at p; returns it.
    Index split(Index a, Index b, const Vec3& p)
    {
        const auto fs = facesWith(a, b);
        const Index m = addVertex(p);
        for (std::uint32_t f : fs) {
            const auto t = tri[f];
            int k = 0;
            while (!((t[k] == a && t[(k + 1) % 3] == b) || (t[k] == b && t[(k + 1) % 3] == a))) ++k;
            const Index x = t[k], y = t[(k + 1) % 3], c = t[(k + 2) % 3];
            kill(f);
            addTri(x, m, c);
            addTri(m, y, c);
        }
        return m;
    }
    /// Link condition of the border edge {o, s}: the ends' common neighbours are exactly the
    /// apexes of its faces, and the collapse leaves a face.
    bool collapseLegal(Index o, Index s) const
    {
        const auto fs = facesWith(o, s);
        if (fs.empty()) return false;
        if (vf[o].size() == fs.size() && vf[s].size() == fs.size()) return false;
        const auto no = neighbours(o), ns = neighbours(s);
        std::size_t common = 0;
        for (std::size_t i = 0, j = 0; i < no.size() && j < ns.size();) {
            if (no[i] < ns[j])
                ++i;
            else if (ns[j] < no[i])
                ++j;
            else
                ++common, ++i, ++j;
        }
        return common == fs.size();
    }
    /// Collapses o into s (s keeps its position).
    void collapse(Index o, Index s)
    {
        const auto faces = vf[o];
        for (std::uint32_t f : faces) {
            if (!alive[f]) continue;
            if (has(tri[f], s)) {
                kill(f);
                continue;
            }
            for (Index& v : tri[f])
                if (v == o) v = s;
            vf[s].push_back(f);
        }
        vf[o].clear();
    }
};

} // namespace

std::vector<BorderChain> borderChains(const core::Mesh& mesh, std::span<const std::uint8_t> faceMask)
{
    if (!faceMask.empty() && faceMask.size() != mesh.faceCount())
        throw core::InputError("border chains: face mask has " + std::to_string(faceMask.size()) + " entries for " +
                               std::to_string(mesh.faceCount()) + " faces");
    const auto uses = edgeUses(mesh, faceMask);
    std::vector<std::pair<Index, Index>> border;
    for (std::size_t i = 0; i < uses.size();) {
        std::size_t j = i;
        while (j < uses.size() && uses[j].lo == uses[i].lo && uses[j].hi == uses[i].hi) ++j;
        if (j - i == 1) border.emplace_back(uses[i].a, uses[i].b);
        i = j;
    }
    return traceChains(mesh.vertexCount(), std::move(border));
}

std::vector<BorderChain> cutBorderChains(const core::Mesh& mesh, std::span<const FaceClass> faceClass)
{
    if (faceClass.size() != mesh.faceCount())
        throw core::InputError("cut border chains: " + std::to_string(faceClass.size()) + " face classes for " +
                               std::to_string(mesh.faceCount()) + " faces");
    std::vector<std::uint8_t> preserved(mesh.faceCount());
    for (std::size_t f = 0; f < preserved.size(); ++f) preserved[f] = faceClass[f] == FaceClass::Preserved;
    const auto all = edgeUses(mesh, {});
    const auto kept = edgeUses(mesh, preserved);
    std::vector<std::pair<Index, Index>> border;
    std::size_t a = 0;
    for (std::size_t i = 0; i < kept.size();) {
        std::size_t j = i;
        while (j < kept.size() && kept[j].lo == kept[i].lo && kept[j].hi == kept[i].hi) ++j;
        if (j - i == 1) {
            while (a < all.size() && std::tie(all[a].lo, all[a].hi) < std::tie(kept[i].lo, kept[i].hi)) ++a;
            std::size_t b = a;
            while (b < all.size() && all[b].lo == kept[i].lo && all[b].hi == kept[i].hi) ++b;
            if (b - a >= 2) border.emplace_back(kept[i].a, kept[i].b);
        }
        i = j;
    }
    return traceChains(mesh.vertexCount(), std::move(border));
}

std::vector<double> isotonicRegression(std::span<const double> y, std::span<const double> w)
{
    if (!w.empty() && w.size() != y.size())
        throw core::UsageError("isotonic regression: " + std::to_string(w.size()) + " weights for " +
                               std::to_string(y.size()) + " values");
    struct Block {
        double sum, weight;
        std::size_t count;
        double mean() const { return sum / weight; }
    };
    std::vector<Block> blocks;
    for (std::size_t i = 0; i < y.size(); ++i) {
        const double wi = w.empty() ? 1.0 : w[i];
        if (!(wi > 0)) throw core::UsageError("isotonic regression: weight " + std::to_string(i) + " is not positive");
        blocks.push_back({wi * y[i], wi, 1});
        while (blocks.size() > 1 && blocks[blocks.size() - 2].mean() > blocks.back().mean()) {
            const Block last = blocks.back();
            blocks.pop_back();
            blocks.back().sum += last.sum;
            blocks.back().weight += last.weight;
            blocks.back().count += last.count;
        }
    }
    std::vector<double> x;
    x.reserve(y.size());
    for (const Block& b : blocks) x.insert(x.end(), b.count, b.mean());
    return x;
}

std::vector<double> solveStitchParameterisation(std::span<const double> d, std::span<const double> r, double alpha,
                                                double minGap)
{
    if (!(alpha >= 0 && alpha <= 1)) throw core::UsageError("eq. 4.8: alpha must be in [0, 1]");
    if (!(minGap >= 0)) throw core::UsageError("eq. 4.8: the minimum gap must be >= 0");
    if (d.size() != r.size())
        throw core::UsageError("eq. 4.8: " + std::to_string(d.size()) + " deformation targets for " +
                               std::to_string(r.size()) + " regularity targets");
    std::vector<double> c(d.size());
    for (std::size_t i = 0; i < c.size(); ++i) c[i] = alpha * d[i] + (1 - alpha) * r[i] - double(i) * minGap;
    std::vector<double> t = isotonicRegression(c);
    for (std::size_t i = 0; i < t.size(); ++i) t[i] += double(i) * minGap;
    return t;
}

StitchedMesh stitchBoundaries(std::span<const BlendInput> inputs, const BlendSurface& blend, const StitchParams& params,
                              core::Progress& progress)
{
    stitchParamTable().validate(params, "stitch");
    if (inputs.empty() || inputs.size() > 2)
        throw core::UsageError("stitch: expected 1 or 2 inputs, got " + std::to_string(inputs.size()));
    for (std::size_t i = 0; i < inputs.size(); ++i) {
        inputs[i].mesh.validate("stitch input " + std::to_string(i));
        if (inputs[i].faceClass.size() != inputs[i].mesh.faceCount())
            throw core::InputError("stitch input " + std::to_string(i) + ": " +
                                   std::to_string(inputs[i].faceClass.size()) + " face classes for " +
                                   std::to_string(inputs[i].mesh.faceCount()) + " faces");
    }
    const core::Mesh& surface = blend.surface;
    surface.validate("blend surface");
    progress.report(0.0, "regularising");

    StitchedMesh out;
    StitchStatistics& st = out.statistics;

    // The preserved vertices and faces, in their final numbering.
    std::vector<std::vector<Index>> preservedIndex(inputs.size());
    for (std::size_t i = 0; i < inputs.size(); ++i) {
        const core::Mesh& m = inputs[i].mesh;
        std::vector<std::uint8_t> used(m.vertexCount(), 0);
        for (std::size_t f = 0; f < m.faceCount(); ++f)
            if (inputs[i].faceClass[f] == FaceClass::Preserved)
                for (Index v : m.face(f)) used[v] = 1;
        preservedIndex[i].assign(m.vertexCount(), kNone);
        for (std::size_t v = 0; v < m.vertexCount(); ++v) {
            if (!used[v]) continue;
            preservedIndex[i][v] = out.mesh.addVertex(m.vertices[v]);
            out.vertexInput.push_back(std::int8_t(i));
            out.sourceVertex.push_back(std::int32_t(v));
            out.surfaceVertex.push_back(-1);
        }
    }
    std::vector<Index> face;
    for (std::size_t i = 0; i < inputs.size(); ++i) {
        const core::Mesh& m = inputs[i].mesh;
        for (std::size_t f = 0; f < m.faceCount(); ++f) {
            if (inputs[i].faceClass[f] != FaceClass::Preserved) continue;
            face.clear();
            for (Index v : m.face(f)) face.push_back(preservedIndex[i][v]);
            out.mesh.addFace(face);
            out.faceInput.push_back(std::int8_t(i));
            out.sourceFace.push_back(std::int32_t(f));
        }
    }
    out.preservedFaces = out.mesh.faceCount();
    out.mesh.units = inputs[0].mesh.units;

    // Step 1: triangulate the surface (shorter diagonal of a quad, fan otherwise) ...
    TriMesh tm;
    for (const Vec3& p : surface.vertices) tm.addVertex(p);
    for (std::size_t f = 0; f < surface.faceCount(); ++f) {
        const auto idx = surface.face(f);
        if (idx.size() == 4) {
            const auto& P = surface.vertices;
            if ((P[idx[0]] - P[idx[2]]).squaredNorm() <= (P[idx[1]] - P[idx[3]]).squaredNorm()) {
                tm.addTri(idx[0], idx[1], idx[2]);
                tm.addTri(idx[0], idx[2], idx[3]);
            } else {
                tm.addTri(idx[0], idx[1], idx[3]);
                tm.addTri(idx[1], idx[2], idx[3]);
            }
        } else {
            for (std::size_t k = 1; k + 1 < idx.size(); ++k) tm.addTri(idx[0], idx[k], idx[k + 1]);
        }
    }
    auto aliveMesh = [&]() {
        core::Mesh m;
        m.vertices = tm.pos;
        for (std::size_t f = 0; f < tm.tri.size(); ++f)
            if (tm.alive[f]) m.addFace(tm.tri[f]);
        return m;
    };
    {
        const core::Mesh m = aliveMesh();
        const auto uses = edgeUses(m, {});
        std::vector<std::uint8_t> hasBorderEdge(m.faceCount(), 0);
        // Faces of each border edge: an edge used once. Edges used by more than two faces are refused.
        std::vector<std::pair<Index, Index>> borderEdges;
        for (std::size_t i = 0; i < uses.size();) {
            std::size_t j = i;
            while (j < uses.size() && uses[j].lo == uses[i].lo && uses[j].hi == uses[i].hi) ++j;
            if (j - i > 2)
                throw core::InputError("blend surface: edge (" + std::to_string(uses[i].lo) + ", " +
                                       std::to_string(uses[i].hi) + ") is used by " + std::to_string(j - i) +
                                       " faces (not a 2-manifold)");
            if (j - i == 1) borderEdges.emplace_back(uses[i].lo, uses[i].hi);
            i = j;
        }
        std::sort(borderEdges.begin(), borderEdges.end());
        for (std::size_t f = 0; f < m.faceCount(); ++f) {
            const auto idx = m.face(f);
            for (int k = 0; k < 3; ++k) {
                const Index a = idx[k], b = idx[(k + 1) % 3];
                if (std::binary_search(borderEdges.begin(), borderEdges.end(),
                                       std::pair{std::min(a, b), std::max(a, b)}))
                    hasBorderEdge[f] = 1;
            }
        }
        // ... and open its face set, the outside being one more face (index F) outside the set.
        if (params.regularisationIterations > 0 && !borderEdges.empty()) {
            const FaceAdjacency base = faceAdjacency(m);
            FaceAdjacency adj;
            const std::size_t F = m.faceCount();
            adj.start.assign(1, 0);
            for (std::size_t f = 0; f < F; ++f) {
                for (std::uint32_t g : base.of(f)) adj.neighbours.push_back(g);
                if (hasBorderEdge[f]) adj.neighbours.push_back(std::uint32_t(F));
                adj.start.push_back(std::uint32_t(adj.neighbours.size()));
            }
            for (std::size_t f = 0; f < F; ++f)
                if (hasBorderEdge[f]) adj.neighbours.push_back(std::uint32_t(f));
            adj.start.push_back(std::uint32_t(adj.neighbours.size()));
            std::vector<std::uint8_t> mask(F + 1, 1);
            mask[F] = 0;
            openFaces(adj, mask, params.regularisationIterations);
            // tm has no dead faces yet: face f of m is triangle f of tm.
            for (std::size_t f = 0; f < F; ++f)
                if (!mask[f]) {
                    tm.kill(std::uint32_t(f));
                    ++st.regularisedFaces;
                }
        }
    }
    // Vertices where several fans meet: keep the largest fan (ties: the one with the lowest face).
    for (bool changed = true; changed;) {
        changed = false;
        for (Index v = 0; v < tm.pos.size(); ++v) {
            auto faces = tm.vf[v];
            if (faces.size() < 2) continue;
            std::sort(faces.begin(), faces.end());
            std::vector<int> fan(faces.size(), -1);
            int fans = 0;
            for (std::size_t s = 0; s < faces.size(); ++s) {
                if (fan[s] >= 0) continue;
                std::vector<std::size_t> stack{s};
                fan[s] = fans;
                while (!stack.empty()) {
                    const std::size_t a = stack.back();
                    stack.pop_back();
                    for (std::size_t b = 0; b < faces.size(); ++b) {
                        if (fan[b] >= 0) continue;
                        int shared = 0; // vertices shared besides v: 1 means an edge through v
                        for (Index x : tm.tri[faces[a]])
                            if (x != v && TriMesh::has(tm.tri[faces[b]], x)) ++shared;
                        if (shared >= 1) {
                            fan[b] = fans;
                            stack.push_back(b);
                        }
                    }
                }
                ++fans;
            }
            if (fans < 2) continue;
            std::vector<std::size_t> size(std::size_t(fans), 0);
            for (int k : fan) ++size[std::size_t(k)];
            const int keep =
                int(std::max_element(size.begin(), size.end()) - size.begin()); // first largest = lowest face
            for (std::size_t s = 0; s < faces.size(); ++s)
                if (fan[s] != keep) {
                    tm.kill(faces[s]);
                    ++st.regularisedFaces;
                }
            changed = true;
        }
    }
    progress.report(0.15, "pairing");

    // Step 2: E_p (per input, in final vertex numbering) and E_q (closed loops of the surface).
    struct PChain {
        std::vector<Index> vertices; ///< final (output) indices
        bool closed;
    };
    std::vector<PChain> Ep;
    for (std::size_t i = 0; i < inputs.size(); ++i)
        for (auto& c : cutBorderChains(inputs[i].mesh, inputs[i].faceClass)) {
            PChain p{{}, c.closed};
            for (Index v : c.vertices) p.vertices.push_back(preservedIndex[i][v]);
            if (p.vertices.size() >= 2) Ep.push_back(std::move(p));
        }
    std::vector<BorderChain> Eq;
    for (auto& c : borderChains(aliveMesh()))
        if (c.closed && c.vertices.size() >= 3) Eq.push_back(std::move(c));
    st.preservedChains = Ep.size();
    st.surfaceLoops = Eq.size();

    // Step 3: pairing by the symmetric average closest-point distance.
    auto positions = [](const std::vector<Vec3>& all, const std::vector<Index>& idx) {
        std::vector<Vec3> p;
        p.reserve(idx.size());
        for (Index v : idx) p.push_back(all[v]);
        return p;
    };
    std::vector<std::vector<Vec3>> EpPos, EqPos;
    for (const auto& c : Ep) EpPos.push_back(positions(out.mesh.vertices, c.vertices));
    for (const auto& c : Eq) EqPos.push_back(positions(tm.pos, c.vertices));
    std::vector<double> EpEdge; // mean edge length
    for (std::size_t p = 0; p < Ep.size(); ++p) {
        const auto raw = arcLengths(EpPos[p], Ep[p].closed);
        EpEdge.push_back(raw.back() / double(raw.size() - 1));
    }
    std::vector<std::tuple<double, std::size_t, std::size_t>> candidates;
    for (std::size_t p = 0; p < Ep.size(); ++p)
        for (std::size_t q = 0; q < Eq.size(); ++q) {
            double dq = 0, dp = 0;
            for (const Vec3& x : EqPos[q]) dq += closestOnPolyline(EpPos[p], Ep[p].closed, x).distance;
            // Orientation: each e_p edge against the e_q edge closest to its midpoint, e_q in
            // its faces' direction; they must run opposite ways (the surface lies on the
            // other side of the seam).
            const std::size_t m = EpPos[p].size(), segments = Ep[p].closed ? m : m - 1;
            double agreement = 0;
            for (std::size_t j = 0; j < segments; ++j) {
                const Vec3& a = EpPos[p][j];
                const Vec3& b = EpPos[p][(j + 1) % m];
                const PolylinePoint pp = closestOnPolyline(EqPos[q], true, 0.5 * (a + b));
                const Vec3 qe = EqPos[q][(pp.segment + 1) % EqPos[q].size()] - EqPos[q][pp.segment];
                const double n = (b - a).norm() * qe.norm();
                if (n > 0) agreement += (b - a).dot(qe) / n;
            }
            if (!(agreement <= -0.5 * double(segments))) {
                ++st.incompatiblePairs;
                continue;
            }
            for (const Vec3& x : EpPos[p]) dp += closestOnPolyline(EqPos[q], true, x).distance;
            const double d = 0.5 * (dq / double(EqPos[q].size()) + dp / double(EpPos[p].size()));
            if (params.pairDistanceLimit > 0 && d > params.pairDistanceLimit * EpEdge[p]) {
                ++st.distantPairs;
                continue;
            }
            candidates.emplace_back(d, p, q);
        }
    progress.check();
    std::sort(candidates.begin(), candidates.end());
    std::vector<std::uint8_t> pUsed(Ep.size(), 0), qUsed(Eq.size(), 0);
    std::vector<std::pair<std::size_t, std::size_t>> pairs;
    for (const auto& [d, p, q] : candidates) {
        if (pUsed[p] || qUsed[q]) continue;
        pUsed[p] = qUsed[q] = 1;
        pairs.emplace_back(p, q);
        st.worstPairDistance = std::max(st.worstPairDistance, d);
        if (pairs.size() == std::min(Ep.size(), Eq.size())) break;
    }
    std::sort(pairs.begin(), pairs.end());
    st.pairs = pairs.size();

    // Discard the surface components none of whose loops is paired.
    {
        std::vector<Index> parent(tm.pos.size());
        std::iota(parent.begin(), parent.end(), Index(0));
        auto find = [&](Index x) {
            while (parent[x] != x) x = parent[x] = parent[parent[x]];
            return x;
        };
        for (std::size_t f = 0; f < tm.tri.size(); ++f)
            if (tm.alive[f]) {
                parent[find(tm.tri[f][1])] = find(tm.tri[f][0]);
                parent[find(tm.tri[f][2])] = find(tm.tri[f][0]);
            }
        // A closed component (no border loop) is a whole new piece: kept. It is what a
        // Detach of a part without any vertex weighted 1 by its subtree gives (no preserved
        // face: the part is all new surface, e.g. FBX/animation_with_skeleton.fbx).
        std::vector<std::uint8_t> pairedRoot(tm.pos.size(), 0), hasLoop(tm.pos.size(), 0);
        for (const auto& pq : pairs) pairedRoot[find(Eq[pq.second].vertices.front())] = 1;
        for (const auto& eq : Eq)
            if (!eq.vertices.empty()) hasLoop[find(eq.vertices.front())] = 1;
        for (std::size_t f = 0; f < tm.tri.size(); ++f)
            if (tm.alive[f] && !pairedRoot[find(tm.tri[f][0])] && hasLoop[find(tm.tri[f][0])]) {
                tm.kill(std::uint32_t(f));
                ++st.discardedFaces;
            }
    }
    progress.report(0.3, "stitching");

    // Steps 4-6 per pair.
    std::vector<Index> workToOutput(tm.pos.size(), kNone); // split vertices -> preserved output vertex
    for (std::size_t pi = 0; pi < pairs.size(); ++pi) {
        progress.check();
        const PChain& ep = Ep[pairs[pi].first];
        const std::vector<Vec3>& P = EpPos[pairs[pi].first];
        const std::vector<Index>& Q = Eq[pairs[pi].second].vertices;
        const std::size_t m = P.size(), k = Q.size();
        const bool closedP = ep.closed;
        const auto sP = arcLengths(smoothChain(P, closedP, params.chainSmoothingIterations), closedP);
        const double LP = sP.back();
        auto lpAt = [&](const PolylinePoint& pp) {
            const double a = sP[pp.segment], b = sP[pp.segment + 1];
            return a + pp.u * (b - a);
        };
        // s_q: closest to e_p (closed) or to its first vertex (open).
        std::size_t sq = 0;
        double sqBest = std::numeric_limits<double>::infinity();
        for (std::size_t i = 0; i < k; ++i) {
            const Vec3& x = tm.pos[Q[i]];
            const double d = closedP ? closestOnPolyline(P, true, x).distance : (x - P[0]).norm();
            if (d < sqBest) sqBest = d, sq = i;
        }
        const double offset = closedP ? lpAt(closestOnPolyline(P, true, tm.pos[Q[sq]])) : 0.0;
        const double gap = params.minGapFraction * LP / double(k);
        // e_q against its faces' direction: the orientation that matches e_p (the pairing
        // refused loops that do not run against e_p).
        std::vector<Index> seq;
        for (std::size_t i = 0; i < k; ++i) seq.push_back(Q[(sq + k - i) % k]);
        const std::vector<Vec3> qp = positions(tm.pos, seq);
        // An open e_p covers e_q from s_q to the vertex closest to e_p's last vertex; the rest
        // of e_q is the gap between e_p's ends and is not parameterised.
        std::size_t used = k;
        if (!closedP) {
            double bestEnd = std::numeric_limits<double>::infinity();
            for (std::size_t i = 0; i < k; ++i) {
                const double d = (qp[i] - P[m - 1]).norm();
                if (d < bestEnd) bestEnd = d, used = i + 1;
            }
        }
        const auto sQ = arcLengths(smoothChain(qp, true, params.chainSmoothingIterations), true);
        const double scale = closedP && sQ.back() > 0 ? LP / sQ.back() : 1.0;
        std::vector<double> dT(used), rT(used);
        for (std::size_t i = 0; i < used; ++i) {
            rT[i] = sQ[i] * scale;
            double x = lpAt(closestOnPolyline(P, closedP, qp[i]));
            if (closedP && LP > 0) {
                x = std::fmod(x - offset, LP);
                if (x < 0) x += LP;
                double bestX = x;
                for (double cand : {x - LP, x + LP})
                    if (std::abs(cand - rT[i]) < std::abs(bestX - rT[i])) bestX = cand;
                x = bestX;
            }
            dT[i] = x;
        }
        std::vector<double> t = solveStitchParameterisation(dT, rT, params.alpha, gap);
        for (std::size_t i = used; i < k; ++i) t.push_back(t[used - 1] + LP + 1.0 + double(i - used + 1));
        if (closedP && t.back() - t.front() > LP - gap && t.back() > t.front()) {
            // Leave the closing edge an interval of at least `gap` (the wrap back to s_q).
            const double f = (LP - gap) / (t.back() - t.front());
            for (double& x : t) x = t.front() + (x - t.front()) * f;
        }
        // Step 5: the e_q edge of every e_p vertex; the closing edge (v_k, v_1) takes the
        // values >= t_k, then those < t_1 (wrapped).
        struct Insert {
            std::size_t edge;
            double key;
            std::size_t j;
            bool operator<(const Insert& o) const { return std::tie(edge, key, j) < std::tie(o.edge, o.key, o.j); }
        };
        std::vector<Insert> inserts;
        const double wrap = (t.back() - t.front()) + LP + 1.0;
        for (std::size_t j = 0; j < m; ++j) {
            double l = sP[j];
            if (closedP && LP > 0) {
                l = std::fmod(l - offset, LP);
                if (l < 0) l += LP;
            }
            if (l < t.front()) {
                inserts.push_back({k - 1, l + wrap, j});
            } else {
                const std::size_t e = std::size_t(std::upper_bound(t.begin(), t.end(), l) - t.begin()) - 1;
                inserts.push_back({e, l, j});
            }
        }
        std::sort(inserts.begin(), inserts.end());
        struct BorderVertex {
            Index v;
            std::int64_t pj; ///< e_p vertex of a split vertex, -1 for an old one
        };
        std::vector<BorderVertex> B;
        std::size_t ins = 0;
        for (std::size_t i = 0; i < k; ++i) {
            B.push_back({seq[i], -1});
            Index a = seq[i];
            const Index b = seq[(i + 1) % k];
            for (; ins < inserts.size() && inserts[ins].edge == i; ++ins) {
                const std::size_t j = inserts[ins].j;
                const Index s = tm.split(a, b, P[j]);
                workToOutput.push_back(kNone);
                workToOutput[s] = ep.vertices[j];
                B.push_back({s, std::int64_t(j)});
                ++st.splits;
                a = s;
            }
        }
        // Step 6: collapse each run of old vertices between consecutive split vertices.
        std::vector<std::size_t> splitAt;
        for (std::size_t i = 0; i < B.size(); ++i)
            if (B[i].pj >= 0) splitAt.push_back(i);
        for (std::size_t r = 0; r < splitAt.size(); ++r) {
            const std::size_t ia = splitAt[r], ib = splitAt[(r + 1) % splitAt.size()];
            if (!closedP && B[ia].pj == std::int64_t(m - 1) && B[ib].pj == 0) continue; // the open ends' gap
            std::vector<Index> run{B[ia].v};
            for (std::size_t i = (ia + 1) % B.size(); i != ib; i = (i + 1) % B.size()) run.push_back(B[i].v);
            run.push_back(B[ib].v);
            if (run.size() <= 2) continue;
            // Front half (by border arc length) goes to the first split vertex, the rest to the last.
            std::vector<double> len(run.size(), 0.0);
            for (std::size_t i = 1; i < run.size(); ++i)
                len[i] = len[i - 1] + (tm.pos[run[i]] - tm.pos[run[i - 1]]).norm();
            std::vector<std::pair<Index, bool>> seqRun; // vertex, goes to the front split vertex
            for (std::size_t i = 0; i < run.size(); ++i) seqRun.emplace_back(run[i], len[i] <= 0.5 * len.back());
            while (seqRun.size() > 2) {
                const bool atFront = seqRun[1].second;
                const std::size_t i = atFront ? 1 : seqRun.size() - 2;
                const Index o = seqRun[i].first;
                const Index s = seqRun[atFront ? 0 : seqRun.size() - 1].first;
                const Index other = seqRun[atFront ? seqRun.size() - 1 : 0].first;
                if (tm.collapseLegal(o, s)) {
                    tm.collapse(o, s);
                    ++st.collapses;
                } else if (seqRun.size() == 3 && tm.collapseLegal(o, other)) {
                    tm.collapse(o, other);
                    ++st.collapses;
                } else {
                    // Hole filling: the ear triangle of o's border neighbours, oriented like
                    // the faces next to it.
                    const Index p = seqRun[i - 1].first, n = seqRun[i + 1].first;
                    if (p == n) {
                        st.unresolved += seqRun.size() - 2;
                        break;
                    }
                    if (tm.facesWith(p, n).size() == 2) {
                        // An inner edge joins o's border neighbours (it blocks both the
                        // collapse and the ear): split it at its midpoint first.
                        tm.split(p, n, 0.5 * (tm.pos[p] + tm.pos[n]));
                        workToOutput.push_back(kNone);
                        ++st.blockingSplits;
                        if (tm.collapseLegal(o, s)) {
                            tm.collapse(o, s);
                            ++st.collapses;
                            seqRun.erase(seqRun.begin() + std::ptrdiff_t(i));
                            continue;
                        }
                    }
                    const auto np = tm.neighbours(p);
                    if (std::binary_search(np.begin(), np.end(), n)) {
                        st.unresolved += seqRun.size() - 2;
                        break;
                    }
                    if (tm.forward(p, o))
                        tm.addTri(o, p, n);
                    else
                        tm.addTri(p, o, n);
                    ++st.holeFillTriangles;
                }
                seqRun.erase(seqRun.begin() + std::ptrdiff_t(i));
            }
        }
        progress.report(0.3 + 0.5 * double(pi + 1) / double(pairs.size()), "stitching");
    }

    // Step 7: the two smoothing passes, border vertices fixed.
    progress.report(0.8, "smoothing");
    const std::size_t W = tm.pos.size();
    std::vector<std::vector<Index>> nb(W);
    std::vector<std::uint8_t> border(W, 0), used(W, 0);
    for (Index v = 0; v < W; ++v) {
        if (tm.vf[v].empty()) continue;
        used[v] = 1;
        nb[v] = tm.neighbours(v);
        for (Index w : nb[v])
            if (tm.facesWith(v, w).size() == 1) border[v] = 1;
        if (workToOutput[v] != kNone) border[v] = 1;
    }
    std::vector<double> weight(W, 0.0);
    const bool haveOrigins = blend.origins.size() == surface.vertexCount();
    if (haveOrigins) {
        for (Index v = 0; v < W && v < surface.vertexCount(); ++v) {
            const double s = std::max(blend.origins[v][0].select, blend.origins[v][1].select);
            weight[v] = std::clamp((s - params.adaptiveThreshold) / (1 - params.adaptiveThreshold), 0.0, 1.0);
        }
    } else {
        std::vector<int> dist(W, -1);
        std::vector<Index> frontier;
        for (Index v = 0; v < W; ++v)
            if (used[v] && border[v]) dist[v] = 0, frontier.push_back(v);
        for (int d = 1; !frontier.empty() && d <= params.adaptiveRings + 1; ++d) {
            std::vector<Index> nextFrontier;
            for (Index v : frontier)
                for (Index w : nb[v])
                    if (dist[w] < 0) dist[w] = d, nextFrontier.push_back(w);
            frontier.swap(nextFrontier);
        }
        for (Index v = 0; v < W; ++v)
            if (dist[v] > 0) weight[v] = std::max(0.0, 1.0 - double(dist[v] - 1) / double(params.adaptiveRings));
    }
    auto smooth = [&](int iterations, auto weightOf) {
        std::vector<Vec3> next = tm.pos;
        for (int it = 0; it < iterations; ++it) {
            progress.check();
            for (Index v = 0; v < W; ++v) {
                if (!used[v] || border[v] || nb[v].empty()) continue;
                Vec3 mean = Vec3::Zero();
                for (Index w : nb[v]) mean += tm.pos[w];
                mean /= double(nb[v].size());
                next[v] = tm.pos[v] + weightOf(v) * (mean - tm.pos[v]);
            }
            tm.pos.swap(next);
            next = tm.pos;
        }
    };
    smooth(params.adaptiveIterations, [&](Index v) { return weight[v]; });
    smooth(params.smoothingIterations, [&](Index) { return params.smoothingWeight; });

    // The joined mesh.
    progress.report(0.95, "joining");
    for (Index v = 0; v < W; ++v) {
        if (!used[v] || workToOutput[v] != kNone) continue;
        workToOutput[v] = out.mesh.addVertex(tm.pos[v]);
        out.vertexInput.push_back(-1);
        out.sourceVertex.push_back(-1);
        out.surfaceVertex.push_back(v < surface.vertexCount() ? std::int32_t(v) : -1);
    }
    for (std::size_t f = 0; f < tm.tri.size(); ++f) {
        if (!tm.alive[f]) continue;
        const auto& tr = tm.tri[f];
        out.mesh.addTriangle(workToOutput[tr[0]], workToOutput[tr[1]], workToOutput[tr[2]]);
        out.faceInput.push_back(-1);
        out.sourceFace.push_back(-1);
    }
    progress.report(1.0, "joining");
    return out;
}

} // namespace fresa::composer
