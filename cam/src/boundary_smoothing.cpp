// Fresa — chart boundary smoothing by membership diffusion and face splitting (seed A.3.3, Fig. A.8).
// SPDX-License-Identifier: GPL-3.0-or-later
#include "fresa/cam/boundary_smoothing.hpp"

#include "fresa/core/error.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <string>
#include <utility>

namespace fresa::cam {

using core::Index;
using core::Vec3;

const core::ParamTable<BoundarySmoothingParams>& boundarySmoothingParamTable()
{
    static const core::ParamTable<BoundarySmoothingParams> t{
        {"boundary-smoothing", &BoundarySmoothingParams::enabled,
         "smooth the chart boundaries and split the faces along them (seed A.3.3, Fig. A.8)"},
        {"boundary-smoothing-iterations", &BoundarySmoothingParams::iterations, "", 0, 200,
         "Laplacian iterations of the chart-membership diffusion (more: smoother, rounder boundaries)"},
        {"boundary-min-split", &BoundarySmoothingParams::minSplit, "", 0.01, 0.45,
         "a boundary cut nearer than this fraction of an edge to one end snaps to that vertex (no slivers)"}};
    return t;
}

MeshRefinement MeshRefinement::identity(const core::Mesh& triangles)
{
    MeshRefinement r;
    r.sourceVertices = triangles.vertexCount();
    r.sourceFaces = triangles.faceCount();
    r.vertexSources.resize(r.sourceVertices);
    r.vertexWeights.assign(r.sourceVertices, {1.0, 0.0, 0.0});
    for (std::size_t v = 0; v < r.sourceVertices; ++v) r.vertexSources[v] = {Index(v), Index(v), Index(v)};
    for (std::size_t f = 0; f < r.sourceFaces; ++f) {
        const auto c = triangles.face(f);
        r.faces.push_back({c[0], c[1], c[2]});
        r.faceParent.push_back(static_cast<std::uint32_t>(f));
    }
    return r;
}

namespace {

std::vector<Vec3> refinedPositions(const MeshRefinement& r, const std::vector<Vec3>& src)
{
    std::vector<Vec3> out(r.vertexCount());
    for (std::size_t v = 0; v < r.vertexCount(); ++v) {
        const auto& s = r.vertexSources[v];
        const auto& w = r.vertexWeights[v];
        if (v < r.sourceVertices) {
            out[v] = src[s[0]]; // exact copy of the source vertex
        } else {
            Vec3 p = Vec3::Zero();
            for (int k = 0; k < 3; ++k)
                if (w[k] != 0.0) p += w[k] * src[s[k]];
            out[v] = p;
        }
    }
    return out;
}

double triArea(const Vec3& a, const Vec3& b, const Vec3& c)
{
    return 0.5 * (b - a).cross(c - a).norm();
}

// Shape quality in [0, 1] (1: equilateral): 4 sqrt(3) area / sum of squared edges.
double quality(const Vec3& a, const Vec3& b, const Vec3& c)
{
    const double s = (b - a).squaredNorm() + (c - b).squaredNorm() + (a - c).squaredNorm();
    return s > 0 ? 4.0 * std::sqrt(3.0) * triArea(a, b, c) / s : 0.0;
}

using Sparse = std::vector<std::pair<int, double>>; // (chart, weight), ascending chart

double weightOf(const Sparse& s, int chart)
{
    for (const auto& [c, w] : s)
        if (c == chart) return w;
    return 0.0;
}

struct EdgeTable {
    std::vector<std::pair<Index, Index>> ends;   // lo < hi, ascending
    std::vector<std::uint32_t> cornerEdge;       // 3F: edge of corner k (c_k -> c_k+1)
    std::vector<std::uint32_t> faceStart, faces; // CSR: faces of each edge
};

EdgeTable buildEdges(const core::Mesh& m)
{
    const std::size_t F = m.faceCount();
    struct Item {
        Index lo, hi;
        std::uint32_t corner;
    };
    std::vector<Item> items;
    items.reserve(3 * F);
    for (std::size_t f = 0; f < F; ++f) {
        const auto c = m.face(f);
        for (int k = 0; k < 3; ++k) {
            const Index a = c[k], b = c[(k + 1) % 3];
            items.push_back({std::min(a, b), std::max(a, b), static_cast<std::uint32_t>(3 * f + k)});
        }
    }
    std::sort(items.begin(), items.end(), [](const Item& x, const Item& y) {
        return std::tie(x.lo, x.hi, x.corner) < std::tie(y.lo, y.hi, y.corner);
    });
    EdgeTable e;
    e.cornerEdge.resize(3 * F);
    e.faceStart.push_back(0);
    for (std::size_t i = 0; i < items.size(); ++i) {
        if (i == 0 || items[i].lo != items[i - 1].lo || items[i].hi != items[i - 1].hi) {
            if (i > 0) e.faceStart.push_back(static_cast<std::uint32_t>(e.faces.size()));
            e.ends.emplace_back(items[i].lo, items[i].hi);
        }
        e.cornerEdge[items[i].corner] = static_cast<std::uint32_t>(e.ends.size() - 1);
        e.faces.push_back(items[i].corner / 3);
    }
    if (!items.empty()) e.faceStart.push_back(static_cast<std::uint32_t>(e.faces.size()));
    return e;
}

} // namespace

core::Mesh refineMesh(const MeshRefinement& r, const core::Mesh& mesh)
{
    if (mesh.vertexCount() != r.sourceVertices || mesh.faceCount() != r.sourceFaces)
        throw core::InputError("boundary smoothing: the mesh to refine has " + std::to_string(mesh.vertexCount()) +
                               " vertices and " + std::to_string(mesh.faceCount()) +
                               " faces, the refinement was made for " + std::to_string(r.sourceVertices) + " and " +
                               std::to_string(r.sourceFaces));
    core::Mesh out;
    out.units = mesh.units;
    out.vertices = refinedPositions(r, mesh.vertices);
    out.reserve(out.vertices.size(), r.faceCount());
    for (const auto& t : r.faces) out.addTriangle(t[0], t[1], t[2]);
    const auto& fa = mesh.faceAttr;
    if (!fa.color.empty()) out.faceAttr.color = refineFaceValues<core::Rgba>(r, fa.color);
    if (!fa.label.empty()) out.faceAttr.label = refineFaceValues<std::int32_t>(r, fa.label);
    if (!fa.scalar.empty()) out.faceAttr.scalar = refineFaceValues<double>(r, fa.scalar);
    const auto& va = mesh.vertexAttr;
    auto heaviest = [&](std::size_t v) {
        const auto& w = r.vertexWeights[v];
        const int k = static_cast<int>(std::max_element(w.begin(), w.end()) - w.begin());
        return r.vertexSources[v][static_cast<std::size_t>(k)];
    };
    for (std::size_t v = 0; v < r.vertexCount(); ++v) {
        if (!va.color.empty()) out.vertexAttr.color.push_back(va.color[heaviest(v)]);
        if (!va.label.empty()) out.vertexAttr.label.push_back(va.label[heaviest(v)]);
    }
    if (!va.scalar.empty()) out.vertexAttr.scalar = refineVertexValues(r, va.scalar);
    return out;
}

std::vector<double> refineVertexValues(const MeshRefinement& r, std::span<const double> values)
{
    std::vector<double> out(r.vertexCount());
    for (std::size_t v = 0; v < r.vertexCount(); ++v) {
        const auto& s = r.vertexSources[v];
        const auto& w = r.vertexWeights[v];
        if (v < r.sourceVertices) {
            out[v] = values[s[0]];
            continue;
        }
        double x = 0;
        for (int k = 0; k < 3; ++k)
            if (w[k] != 0.0) x += w[k] * values[s[k]];
        out[v] = x;
    }
    return out;
}

std::vector<std::uint32_t> refineFaceList(const MeshRefinement& r, std::span<const std::uint32_t> sourceFaces)
{
    std::vector<char> in(r.sourceFaces, 0);
    for (const auto f : sourceFaces) in[f] = 1;
    std::vector<std::uint32_t> out;
    for (std::size_t f = 0; f < r.faceCount(); ++f)
        if (in[r.faceParent[f]]) out.push_back(static_cast<std::uint32_t>(f));
    return out;
}

double chartBoundaryLength(const core::Mesh& triangles, std::span<const int> faceChart)
{
    const EdgeTable e = buildEdges(triangles);
    double len = 0;
    for (std::size_t i = 0; i < e.ends.size(); ++i) {
        bool differ = false;
        for (std::uint32_t j = e.faceStart[i] + 1; j < e.faceStart[i + 1]; ++j)
            differ = differ || faceChart[e.faces[j]] != faceChart[e.faces[e.faceStart[i]]];
        if (differ) len += (triangles.vertices[e.ends[i].second] - triangles.vertices[e.ends[i].first]).norm();
    }
    return len;
}

ChartRule visibleChartRule(const Segmentation& seg, const Visibility& vis)
{
    return [&seg, &vis](std::size_t face, int chart) {
        const int own = seg.faceChart[face];
        if (chart == own) return true;
        const auto side = static_cast<int>(vis.sideCount());
        const int dir = seg.charts[static_cast<std::size_t>(chart)].direction;
        if (dir >= side || seg.charts[static_cast<std::size_t>(own)].direction >= side) return false;
        return vis.visible(face, static_cast<std::size_t>(dir));
    };
}

BoundarySmoothingResult smoothBoundaries(const core::Mesh& triangles, std::span<const int> faceChart,
                                         const ChartRule& allowedRule, const BoundarySmoothingParams& params,
                                         core::Progress& progress)
{
    boundarySmoothingParamTable().validate(params, "boundary smoothing");
    triangles.validate("boundary smoothing");
    if (!triangles.isTriangleMesh())
        throw core::InputError("boundary smoothing: the mesh has faces that are not triangles");
    const std::size_t F = triangles.faceCount(), V = triangles.vertexCount();
    if (faceChart.size() != F)
        throw core::InputError("boundary smoothing: " + std::to_string(faceChart.size()) + " chart labels for " +
                               std::to_string(F) + " faces");
    int charts = 0;
    for (std::size_t f = 0; f < F; ++f) {
        if (faceChart[f] < 0)
            throw core::InputError("boundary smoothing: face " + std::to_string(f) + " has the negative chart " +
                                   std::to_string(faceChart[f]));
        charts = std::max(charts, faceChart[f] + 1);
    }
    auto allowed = [&](std::size_t f, int c) { return c == faceChart[f] || !allowedRule || allowedRule(f, c); };

    BoundarySmoothingResult res;
    res.lengthBefore = chartBoundaryLength(triangles, faceChart);
    if (!params.enabled) {
        res.refinement = MeshRefinement::identity(triangles);
        res.faceChart.assign(faceChart.begin(), faceChart.end());
        res.lengthAfter = res.lengthBefore;
        return res;
    }
    progress.report(0.0, "boundary smoothing");
    const auto& P = triangles.vertices;
    const EdgeTable edges = buildEdges(triangles);
    const std::size_t E = edges.ends.size();

    // Vertex neighbours (through edges) and incident faces, CSR.
    std::vector<std::uint32_t> nbStart(V + 1, 0), nb;
    for (const auto& [a, b] : edges.ends) {
        ++nbStart[a + 1];
        ++nbStart[b + 1];
    }
    std::partial_sum(nbStart.begin(), nbStart.end(), nbStart.begin());
    nb.resize(nbStart[V]);
    {
        std::vector<std::uint32_t> at(nbStart.begin(), nbStart.end() - 1);
        for (const auto& [a, b] : edges.ends) {
            nb[at[a]++] = b;
            nb[at[b]++] = a;
        }
    }
    std::vector<std::uint32_t> vfStart(V + 1, 0), vf;
    for (std::size_t f = 0; f < F; ++f)
        for (const Index v : triangles.face(f)) ++vfStart[v + 1];
    std::partial_sum(vfStart.begin(), vfStart.end(), vfStart.begin());
    vf.resize(vfStart[V]);
    {
        std::vector<std::uint32_t> at(vfStart.begin(), vfStart.end() - 1);
        for (std::size_t f = 0; f < F; ++f)
            for (const Index v : triangles.face(f)) vf[at[v]++] = static_cast<std::uint32_t>(f);
    }

    // 1. Memberships: corner-angle shares per chart, then Jacobi diffusion.
    std::vector<Sparse> m(V);
    {
        std::vector<double> total(V, 0.0);
        for (std::size_t f = 0; f < F; ++f) {
            const auto c = triangles.face(f);
            for (int k = 0; k < 3; ++k) {
                const Vec3 u = P[c[(k + 1) % 3]] - P[c[k]], w = P[c[(k + 2) % 3]] - P[c[k]];
                double ang = std::atan2(u.cross(w).norm(), u.dot(w));
                if (!(ang > 0)) ang = 0;
                ang += 1e-12; // a degenerate corner still counts a little
                Sparse& s = m[c[k]];
                auto it = std::lower_bound(s.begin(), s.end(), std::make_pair(faceChart[f], -1e300));
                if (it != s.end() && it->first == faceChart[f])
                    it->second += ang;
                else
                    s.insert(it, {faceChart[f], ang});
                total[c[k]] += ang;
            }
        }
        for (std::size_t v = 0; v < V; ++v)
            for (auto& [c, w] : m[v]) w /= total[v];
    }
    {
        std::vector<Sparse> next(V);
        Sparse acc;
        for (int it = 0; it < params.iterations; ++it) {
            for (std::size_t v = 0; v < V; ++v) {
                const std::uint32_t n0 = nbStart[v], n1 = nbStart[v + 1];
                bool pure = m[v].size() == 1;
                for (std::uint32_t j = n0; pure && j < n1; ++j)
                    pure = m[nb[j]].size() == 1 && m[nb[j]][0].first == m[v][0].first;
                if (pure || n0 == n1) {
                    next[v] = m[v];
                    continue;
                }
                acc.clear();
                for (const auto& [c, w] : m[v]) acc.emplace_back(c, 0.5 * w);
                const double k = 0.5 / double(n1 - n0);
                for (std::uint32_t j = n0; j < n1; ++j)
                    for (const auto& [c, w] : m[nb[j]]) acc.emplace_back(c, k * w);
                std::sort(acc.begin(), acc.end()); // by chart, then weight: fixed summation order
                Sparse& out = next[v];
                out.clear();
                for (const auto& [c, w] : acc) {
                    if (!out.empty() && out.back().first == c)
                        out.back().second += w;
                    else
                        out.emplace_back(c, w);
                }
            }
            std::swap(m, next);
            if (it % 4 == 3) progress.report(0.5 * (it + 1) / params.iterations, "boundary smoothing");
        }
    }

    // 2. Vertex labels: largest membership among the charts every incident face may take.
    // A vertex where no chart suits every incident face is pinned: the boundary keeps
    // passing through it (its cuts snap to it), as on the original mesh.
    std::vector<int> label(V, 0);
    std::vector<char> pinned(V, 0);
    for (std::size_t v = 0; v < V; ++v) {
        Sparse cand = m[v];
        std::sort(cand.begin(), cand.end(), [](const auto& a, const auto& b) {
            return a.second != b.second ? a.second > b.second : a.first < b.first;
        });
        if (cand.empty()) continue; // isolated vertex
        label[v] = cand[0].first;
        pinned[v] = 1;
        for (const auto& [c, w] : cand) {
            bool ok = true;
            for (std::uint32_t j = vfStart[v]; ok && j < vfStart[v + 1]; ++j) ok = allowed(vf[j], c);
            if (ok) {
                label[v] = c;
                pinned[v] = 0;
                break;
            }
        }
    }
    // Cut position of each edge whose ends differ (canonical: from lo to hi).
    std::vector<double> cutT(E, -1.0);
    for (std::size_t e = 0; e < E; ++e) {
        const auto [a, b] = edges.ends[e];
        if (label[a] == label[b]) continue;
        const int A = label[a], B = label[b];
        const double da = weightOf(m[a], A) - weightOf(m[a], B), db = weightOf(m[b], A) - weightOf(m[b], B);
        const double t = pinned[a] ? 0.0 : pinned[b] ? 1.0 : da - db > 0 ? da / (da - db) : 0.5;
        // Near an end the boundary snaps to that vertex: no sliver, and a boundary that
        // already runs along the edges (a tie at its vertices) stays there.
        cutT[e] = t < params.minSplit ? 0.0 : t > 1.0 - params.minSplit ? 1.0 : t;
    }

    // Original component count of each chart (across edges), so a chart is "broken" only
    // when the refinement splits it further.
    auto components = [](std::size_t n, const std::vector<int>& lab,
                         const std::vector<std::pair<std::uint32_t, std::uint32_t>>& adj,
                         std::vector<std::uint32_t>& comp) {
        std::vector<std::uint32_t> parent(n);
        std::iota(parent.begin(), parent.end(), 0u);
        auto find = [&](std::uint32_t x) {
            while (parent[x] != x) x = parent[x] = parent[parent[x]];
            return x;
        };
        for (const auto& [x, y] : adj)
            if (lab[x] == lab[y]) {
                const auto rx = find(x), ry = find(y);
                if (rx != ry) parent[std::max(rx, ry)] = std::min(rx, ry);
            }
        comp.resize(n);
        for (std::size_t i = 0; i < n; ++i) comp[i] = find(static_cast<std::uint32_t>(i));
    };
    auto faceAdjacency = [](const EdgeTable& et) {
        std::vector<std::pair<std::uint32_t, std::uint32_t>> adj;
        for (std::size_t i = 0; i + 1 < et.faceStart.size(); ++i)
            for (std::uint32_t j = et.faceStart[i] + 1; j < et.faceStart[i + 1]; ++j)
                adj.emplace_back(et.faces[et.faceStart[i]], et.faces[j]);
        return adj;
    };
    std::vector<int> origComps(static_cast<std::size_t>(charts), 0), origCount(static_cast<std::size_t>(charts), 0);
    {
        std::vector<int> lab(faceChart.begin(), faceChart.end());
        std::vector<std::uint32_t> comp;
        components(F, lab, faceAdjacency(edges), comp);
        for (std::size_t f = 0; f < F; ++f) {
            ++origCount[static_cast<std::size_t>(faceChart[f])];
            if (comp[f] == f) ++origComps[static_cast<std::size_t>(faceChart[f])];
        }
    }

    // 3./4. Refine; faces that break a rule stay whole; repeat until no chart breaks.
    std::vector<char> whole(F, 0);
    std::vector<char> reverted(static_cast<std::size_t>(charts), 0);
    for (;;) {
        ++res.rounds;
        progress.report(std::min(0.95, 0.5 + 0.05 * res.rounds), "boundary smoothing");
        MeshRefinement r;
        r.sourceVertices = V;
        r.sourceFaces = F;
        r.vertexSources.resize(V);
        r.vertexWeights.assign(V, {1.0, 0.0, 0.0});
        for (std::size_t v = 0; v < V; ++v) r.vertexSources[v] = {Index(v), Index(v), Index(v)};
        std::vector<Index> cutVertex(E, ~Index(0));  // new vertex of a cut edge (none when snapped)
        std::vector<Index> snapVertex(E, ~Index(0)); // the cut point: new vertex or the snapped end
        for (std::size_t e = 0; e < E; ++e) {
            if (cutT[e] < 0) continue;
            if (cutT[e] == 0.0 || cutT[e] == 1.0) { // snapped: the cut point is the end vertex
                snapVertex[e] = cutT[e] == 0.0 ? edges.ends[e].first : edges.ends[e].second;
                continue;
            }
            bool needed = false;
            for (std::uint32_t j = edges.faceStart[e]; j < edges.faceStart[e + 1]; ++j)
                needed = needed || !whole[edges.faces[j]];
            if (!needed) continue;
            cutVertex[e] = snapVertex[e] = static_cast<Index>(r.vertexSources.size());
            r.vertexSources.push_back({edges.ends[e].first, edges.ends[e].second, edges.ends[e].first});
            r.vertexWeights.push_back({1.0 - cutT[e], cutT[e], 0.0});
        }
        std::vector<Vec3> pos = refinedPositions(r, P);
        std::vector<int> chartOf;
        auto emit = [&](std::size_t f, Index a, Index b, Index c, int chart) {
            if (a == b || b == c || c == a) return; // a piece that snapping made empty
            r.faces.push_back({a, b, c});
            r.faceParent.push_back(static_cast<std::uint32_t>(f));
            chartOf.push_back(chart);
        };
        bool changed = false;
        for (std::size_t f = 0; f < F; ++f) {
            const std::size_t firstPiece = r.faces.size(), firstVertex = r.vertexSources.size();
            for (int attempt = 0; attempt < 2; ++attempt) {
                if (attempt == 1) {
                    // A piece took a chart its face may not take: keep the face whole (its
                    // original chart; the cut points on its edges stay, for its neighbours).
                    r.faces.resize(firstPiece);
                    r.faceParent.resize(firstPiece);
                    chartOf.resize(firstPiece);
                    r.vertexSources.resize(firstVertex);
                    r.vertexWeights.resize(firstVertex);
                    pos.resize(firstVertex);
                    whole[f] = 1;
                    changed = true;
                }
                const auto c = triangles.face(f);
                do { // builds the pieces of face f; `break` when done
                    std::array<Index, 3> cut{};
                    int cuts = 0;
                    for (int k = 0; k < 3; ++k) {
                        cut[k] = cutVertex[edges.cornerEdge[3 * f + k]];
                        cuts += cut[k] != ~Index(0);
                    }
                    const std::array<int, 3> L{label[c[0]], label[c[1]], label[c[2]]};
                    if (!whole[f])
                        for (int k = 0; k < 3; ++k) cut[k] = snapVertex[edges.cornerEdge[3 * f + k]];
                    if (whole[f] || (L[0] == L[1] && L[1] == L[2])) {
                        const int chart = whole[f] ? faceChart[f] : L[0];
                        if (cuts == 0) {
                            emit(f, c[0], c[1], c[2], chart);
                            break;
                        }
                        // Fan from the first cut point over the polygon with every cut point.
                        int k0 = 0;
                        while (cut[k0] == ~Index(0)) ++k0;
                        std::vector<Index> poly;
                        for (int i = 1; i <= 3; ++i) {
                            const int k = (k0 + i) % 3;
                            poly.push_back(c[k]);
                            if (k != k0 && cut[k] != ~Index(0)) poly.push_back(cut[k]);
                        }
                        for (std::size_t i = 0; i + 1 < poly.size(); ++i) emit(f, cut[k0], poly[i], poly[i + 1], chart);
                        break;
                    }
                    if (L[0] != L[1] && L[1] != L[2] && L[2] != L[0]) {
                        // Three charts: around the mean of the three cut points; the centroid when snapping put that mean
                        // near the triangle's border.
                        const Index z = static_cast<Index>(r.vertexSources.size());
                        std::array<double, 3> w{0, 0, 0};
                        for (int k = 0; k < 3; ++k) {
                            const auto& s = r.vertexSources[cut[k]];
                            const auto& sw = r.vertexWeights[cut[k]];
                            for (int q = 0; q < 3; ++q)
                                for (int j = 0; j < 3; ++j)
                                    if (sw[q] != 0.0 && c[j] == s[q]) w[j] += sw[q] / 3.0;
                        }
                        if (*std::min_element(w.begin(), w.end()) < 0.1) w = {1.0 / 3, 1.0 / 3, 1.0 / 3};
                        r.vertexSources.push_back({c[0], c[1], c[2]});
                        r.vertexWeights.push_back(w);
                        pos.push_back(w[0] * P[c[0]] + w[1] * P[c[1]] + w[2] * P[c[2]]);
                        for (int k = 0; k < 3; ++k) {
                            emit(f, c[k], cut[k], z, L[k]);
                            emit(f, c[k], z, cut[(k + 2) % 3], L[k]);
                        }
                        break;
                    }
                    { // Two charts: corner k is alone.
                        const int k = L[1] == L[2] ? 0 : L[0] == L[2] ? 1 : 2;
                        const Index a = c[k], b = c[(k + 1) % 3], cc = c[(k + 2) % 3];
                        const Index p = cut[k], q = cut[(k + 2) % 3];
                        emit(f, a, p, q, L[k]);
                        const double q1 = std::min(quality(pos[p], pos[b], pos[cc]), quality(pos[p], pos[cc], pos[q]));
                        const double q2 = std::min(quality(pos[p], pos[b], pos[q]), quality(pos[b], pos[cc], pos[q]));
                        const int other = L[(k + 1) % 3];
                        if (q1 >= q2) {
                            emit(f, p, b, cc, other);
                            emit(f, p, cc, q, other);
                        } else {
                            emit(f, p, b, q, other);
                            emit(f, b, cc, q, other);
                        }
                    }
                } while (false);
                if (whole[f]) break;
                bool ok = true;
                for (std::size_t g = firstPiece; g < r.faces.size(); ++g) ok = ok && allowed(f, chartOf[g]);
                if (ok) break;
            }
        }

        // Chart check on the refined mesh: components per chart, by area.
        core::Mesh rm;
        rm.vertices = pos;
        rm.reserve(pos.size(), r.faceCount());
        for (const auto& t : r.faces) rm.addTriangle(t[0], t[1], t[2]);
        std::vector<std::uint32_t> comp;
        components(r.faceCount(), chartOf, faceAdjacency(buildEdges(rm)), comp);
        std::vector<double> compArea(r.faceCount(), 0.0);
        for (std::size_t g = 0; g < r.faceCount(); ++g)
            compArea[comp[g]] += triArea(pos[r.faces[g][0]], pos[r.faces[g][1]], pos[r.faces[g][2]]);
        std::vector<std::vector<std::uint32_t>> roots(static_cast<std::size_t>(charts));
        for (std::size_t g = 0; g < r.faceCount(); ++g)
            if (comp[g] == g) roots[static_cast<std::size_t>(chartOf[g])].push_back(static_cast<std::uint32_t>(g));
        std::vector<char> badRoot(r.faceCount(), 0), revertChart(static_cast<std::size_t>(charts), 0);
        for (int ch = 0; ch < charts; ++ch) {
            auto& rs = roots[static_cast<std::size_t>(ch)];
            const int keep = origComps[static_cast<std::size_t>(ch)];
            if (origCount[static_cast<std::size_t>(ch)] > 0 && rs.empty())
                revertChart[static_cast<std::size_t>(ch)] = 1;
            if (static_cast<int>(rs.size()) <= keep) continue;
            std::stable_sort(rs.begin(), rs.end(),
                             [&](std::uint32_t x, std::uint32_t y) { return compArea[x] > compArea[y]; });
            for (std::size_t i = static_cast<std::size_t>(keep); i < rs.size(); ++i) badRoot[rs[i]] = 1;
        }
        // Parents of the pieces in a surplus component stay whole; a surplus component of
        // whole faces only means its chart as a whole must keep its original faces.
        std::vector<char> badHasSplit(r.faceCount(), 0);
        for (std::size_t g = 0; g < r.faceCount(); ++g)
            if (badRoot[comp[g]] && !whole[r.faceParent[g]]) badHasSplit[comp[g]] = 1;
        for (std::size_t g = 0; g < r.faceCount(); ++g) {
            if (!badRoot[comp[g]]) continue;
            if (badHasSplit[comp[g]]) {
                if (!whole[r.faceParent[g]]) {
                    whole[r.faceParent[g]] = 1;
                    changed = true;
                }
            } else {
                revertChart[static_cast<std::size_t>(chartOf[g])] = 1;
            }
        }
        for (int ch = 0; ch < charts; ++ch) {
            if (!revertChart[static_cast<std::size_t>(ch)] || reverted[static_cast<std::size_t>(ch)]) continue;
            reverted[static_cast<std::size_t>(ch)] = 1;
            for (std::size_t f = 0; f < F; ++f)
                if (faceChart[f] == ch && !whole[f]) {
                    whole[f] = 1;
                    changed = true;
                }
            for (std::size_t g = 0; g < r.faceCount(); ++g)
                if (chartOf[g] == ch && !whole[r.faceParent[g]]) {
                    whole[r.faceParent[g]] = 1;
                    changed = true;
                }
        }
        if (!changed) {
            res.refinement = std::move(r);
            res.faceChart = std::move(chartOf);
            res.lengthAfter = chartBoundaryLength(rm, res.faceChart);
            break;
        }
    }
    res.keptFaces = static_cast<std::size_t>(std::count(whole.begin(), whole.end(), 1));
    if (res.lengthAfter > res.lengthBefore) {
        // Boundaries that already ran straight along the edges can come out a little longer
        // (the cut points wiggle across the faces): then the original tessellation stays.
        res.refinement = MeshRefinement::identity(triangles);
        res.faceChart.assign(faceChart.begin(), faceChart.end());
        res.lengthAfter = res.lengthBefore;
        res.keptFaces = F;
    }
    progress.report(1.0, "boundary smoothing");
    return res;
}

} // namespace fresa::cam
