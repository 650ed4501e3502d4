// Fresa — fabrication sequence (seed A.3.5): embedding, chart order, chained exact booleans.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// The only translation unit of this step that includes CGAL (ARCHITECTURE.md: keep its
// heavy headers in few files). The booleans run on Surface_mesh with the Epeck kernel in
// the stock frame, so the exact intersection points of one operation are the input of the
// next (issue 3: "keep exact points between the operations"); only the outputs are
// rounded to double, once per mesh, when converted to the setup frames.
#include "fresa/cam/fabrication.hpp"

#include "fresa/cam/conflict_order.hpp"

#include "fresa/cam/visibility.hpp"
#include "fresa/core/check.hpp"
#include "fresa/core/error.hpp"
#include "fresa/core/io.hpp"

#include <CGAL/Box_intersection_d/Box_with_info_d.h>
#include <CGAL/Exact_predicates_exact_constructions_kernel.h>
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Surface_mesh.h>

// Determinism of the corefinement (issue 3: "byte-identical meshes"). CGAL 5.5's
// Intersection_of_triangle_meshes (PMP/internal/Corefinement/intersection_impl.h) filters
// the face/edge pairs with box_intersection_d on boxes of the policy ID_FROM_BOX_ADDRESS:
// a box's id is its address, and box_intersection_d breaks ties between equal coordinates
// by id. The face boxes and the edge boxes live in two std::vectors, so whether a face box
// sorts before an edge box with the same lower coordinate depends on which vector malloc
// placed lower, which changes from run to run (heap history, mmap threshold). The order of
// the reported pairs then changes the insertion order of the unordered maps that collect
// them, hence the order in which intersection nodes are created and the triangulation of
// the cut faces: same exact geometry, different triangles. On a box the two meshes' boxes
// rarely tie; on curved models, whose later operands reuse grid and cylinder coordinates,
// they tie often. This explicit specialization (the exact type corefinement instantiates
// for Surface_mesh; no other translation unit of Fresa instantiates it) numbers the boxes
// in construction order instead, as CGAL's ID_EXPLICIT policy does: unique ids, and the
// same ones on every run and thread count (a thread-local counter; only the relative order
// within one filtering pass matters). It must precede the corefinement header.
namespace CGAL::Box_intersection_d {
template <>
class Box_with_info_d<double, 3, CGAL::SM_Halfedge_index, ID_FROM_BOX_ADDRESS> : public Box_d<double, 3, ID_NONE> {
public:
    typedef Box_d<double, 3, ID_NONE> Base;
    typedef double NT;
    typedef CGAL::SM_Halfedge_index Info;
    typedef std::size_t ID;

    Box_with_info_d() : m_id(nextId()) {}
    explicit Box_with_info_d(Info h) : m_info(h), m_id(nextId()) {}
    Box_with_info_d(bool complete, Info h) : Base(complete), m_info(h), m_id(nextId()) {}
    Box_with_info_d(NT l[3], NT h[3], Info n) : Base(l, h), m_info(n), m_id(nextId()) {}
    Box_with_info_d(const Bbox_3& b, Info h) : Base(b), m_info(h), m_id(nextId()) {}

    Info info() const { return m_info; }
    ID id() const { return m_id; }

private:
    static ID nextId()
    {
        thread_local ID counter = 0;
        return counter++;
    }
    Info m_info;
    ID m_id;
};
} // namespace CGAL::Box_intersection_d

#include <CGAL/Polygon_mesh_processing/corefinement.h>
#include <CGAL/Polygon_mesh_processing/repair_degeneracies.h>
#include <CGAL/Random.h>

#include <nlohmann/json.hpp>
#include <tbb/parallel_for.h>
#include <tbb/task_group.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <deque>
#include <limits>
#include <map>
#include <numbers>
#include <set>

#include "frame_text.hpp"

namespace fresa::cam {

const core::ParamTable<FabricationParams>& fabricationParamTable()
{
    static const core::ParamTable<FabricationParams> table{
        {"wall-angle", &FabricationParams::wallAngle, "deg", 1.0, 60.0,
         "angle between the tilted walls near a chart's boundary and the milling direction (seed A.3.5: 25)"},
        {"first-layer-offset", &FabricationParams::firstLayerOffset, "mm", 0.0, 100.0,
         "width of the tilted band around each chart before the walls step (seed: 3)"},
        {"step-width", &FabricationParams::stepWidth, "mm", 0.1, 100.0,
         "tread of each step of the walls beyond the tilted band (seed: 5)"},
        {"step-height", &FabricationParams::stepHeight, "mm", 0.1, 1000.0,
         "riser of each step of the walls beyond the tilted band (seed: 15)"},
        {"fab-resolution", &FabricationParams::resolution, "mm", 0.05, 5.0,
         "grid spacing of the embedded shapes; the stock/target meshes are exact to about this"},
        {"protect-margin", &FabricationParams::protectMargin, "mm", 0.0, 100.0,
         "air closer than this to a chart milled later is not cleared (it protects that chart)"},
        {"clear-air", &FabricationParams::clearAir,
         "clear the material beside the model down to the rotation axis (off: the seed's walls only)"},
        {"stock-segments", &FabricationParams::stockSegments, "", 16, 4096,
         "polygon sides of the stock cylinder mesh"},
        {"fab-grid-stagger", &FabricationParams::gridStagger, "", 0.0, 1.0,
         "shift of each side setup's grid along the axis, in cells (golden-ratio sequence; 0: one grid for all)"},
        {"fab-end-setups", &FabricationParams::endSetups, "add the two end setups after the sides"},
        {"fab-bottom-first", &FabricationParams::bottomFirst, "mill the bottom end (x = 0) before the top end"}};
    return table;
}

namespace {

using core::Vec3;
using Kernel = CGAL::Exact_predicates_exact_constructions_kernel;
using EPoint = Kernel::Point_3;
using ESurface = CGAL::Surface_mesh<EPoint>;
namespace PMP = CGAL::Polygon_mesh_processing;
constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kDeg = std::numbers::pi / 180.0;

std::string fmt(double v, int decimals = 2) { return detail::roundedText(v, decimals); }
using detail::rotX;

ESurface toExact(const core::Mesh& m)
{
    ESurface out;
    std::vector<ESurface::Vertex_index> vi(m.vertexCount());
    for (std::size_t i = 0; i < m.vertexCount(); ++i) {
        const Vec3& p = m.vertices[i];
        vi[i] = out.add_vertex(EPoint(p.x(), p.y(), p.z()));
    }
    for (std::size_t f = 0; f < m.faceCount(); ++f) {
        const auto idx = m.face(f);
        for (std::size_t k = 1; k + 1 < idx.size(); ++k)
            if (out.add_face(vi[idx[0]], vi[idx[k]], vi[idx[k + 1]]) == ESurface::null_face())
                throw core::InputError("fabrication: internal mesh is not an oriented 2-manifold at face " +
                                       std::to_string(f));
    }
    return out;
}

using IKernel = CGAL::Exact_predicates_inexact_constructions_kernel;
using IPoint = IKernel::Point_3;
using ISurface = CGAL::Surface_mesh<IPoint>;

/// The mesh with vertices sorted by coordinates, faces lexicographic, each face starting at
/// its smallest vertex: the bytes do not depend on the order in which CGAL built the mesh.
core::Mesh canonical(const core::Mesh& in)
{
    std::vector<core::Index> perm(in.vertexCount());
    for (std::size_t i = 0; i < perm.size(); ++i) perm[i] = static_cast<core::Index>(i);
    std::stable_sort(perm.begin(), perm.end(), [&](core::Index a, core::Index b) {
        const Vec3 &p = in.vertices[a], &q = in.vertices[b];
        if (p.x() != q.x()) return p.x() < q.x();
        if (p.y() != q.y()) return p.y() < q.y();
        return p.z() < q.z();
    });
    std::vector<core::Index> rank(perm.size());
    for (std::size_t i = 0; i < perm.size(); ++i) rank[perm[i]] = static_cast<core::Index>(i);
    std::vector<std::array<core::Index, 3>> tris;
    tris.reserve(in.faceCount());
    for (std::size_t f = 0; f < in.faceCount(); ++f) {
        const auto idx = in.face(f);
        std::array<core::Index, 3> t{rank[idx[0]], rank[idx[1]], rank[idx[2]]};
        while (t[0] > t[1] || t[0] > t[2]) t = {t[1], t[2], t[0]};
        tris.push_back(t);
    }
    std::sort(tris.begin(), tris.end());
    core::Mesh out;
    out.reserve(in.vertexCount(), tris.size());
    for (auto i : perm) out.addVertex(in.vertices[i]);
    for (const auto& t : tris) out.addTriangle(t[0], t[1], t[2]);
    return out;
}

/// core::Mesh of a garbage-free triangle Surface_mesh: vertex i and face f are the
/// Surface_mesh's indices i and f.
core::Mesh toCore(const ISurface& s)
{
    core::Mesh out;
    out.reserve(s.number_of_vertices(), s.number_of_faces());
    for (const auto v : s.vertices()) {
        const IPoint& p = s.point(v);
        out.addVertex({p.x(), p.y(), p.z()});
    }
    for (const auto f : s.faces()) {
        std::array<core::Index, 3> t{};
        int k = 0;
        for (const auto v : CGAL::vertices_around_face(s.halfedge(f), s))
            if (k < 3) t[static_cast<std::size_t>(k++)] = static_cast<core::Index>(static_cast<std::size_t>(v));
        out.addTriangle(t[0], t[1], t[2]);
    }
    return out;
}

/// Vertices (indices) that share their position with another vertex: an STL reader welds
/// them, which would join two sheets at a point or an edge.
std::vector<core::Index> coincidentVertices(const core::Mesh& m)
{
    std::vector<core::Index> order(m.vertexCount());
    for (std::size_t i = 0; i < order.size(); ++i) order[i] = static_cast<core::Index>(i);
    auto key = [&](core::Index i) {
        const Vec3& p = m.vertices[i];
        return std::array<double, 3>{p.x(), p.y(), p.z()};
    };
    std::sort(order.begin(), order.end(), [&](core::Index a, core::Index b) {
        const auto ka = key(a), kb = key(b);
        return ka != kb ? ka < kb : a < b;
    });
    std::vector<core::Index> out;
    for (std::size_t i = 0; i + 1 < order.size(); ++i)
        if (key(order[i]) == key(order[i + 1])) {
            out.push_back(order[i]);
            out.push_back(order[i + 1]);
        }
    std::sort(out.begin(), out.end());
    out.erase(std::unique(out.begin(), out.end()), out.end());
    return out;
}

/// The float nearest to x, as a double. Through a volatile: with -frounding-math, GCC -O3
/// was seen to drop a plain double -> float -> double round trip inside the loops below.
double toFloat(double x)
{
    volatile float f = static_cast<float>(x);
    return static_cast<double>(f);
}

/// What rounding an exact mesh left behind (after the repair).
struct RoundedMesh {
    core::Mesh mesh;              // setup frame, canonical order, float-representable coordinates
    std::size_t collapsedEdges = 0;  // collapses and flips
    std::size_t badFaces = 0;     // degenerate or self-intersecting faces left (0: clean)
    std::size_t coincident = 0;   // vertices sharing a position left (0: clean)
    std::size_t nonManifold = 0, boundary = 0;
};

/// Maps the exact mesh by p -> rot p + off (setup frame) and rounds every coordinate to the
/// nearest float: the binary STL stores floats, so the mesh in memory is the mesh in the
/// file. Rounding moves the points by up to half a float ulp (about 2e-6 mm at 60 mm),
/// which collapses the corefinement's slivers (two vertices on one float point, three on
/// one float line) and can fold a sliver through its neighbour. The repair, on the same
/// (manifold, oriented) connectivity as the exact result: CGAL's remove_degenerate_faces
/// (zero-length edges collapsed, caps flipped, needles collapsed; coordinates stay the
/// existing float points), then, while core::checkMesh finds degenerate (below its area
/// threshold) or self-intersecting faces or two vertices share a position: first the caps
/// among the bad faces (apex within 1e-5 of the bounding-box diagonal from the longest
/// edge) have that edge flipped (no vertex moves); in a round without such a flip, the
/// shortest edge of each bad face (or at such a vertex) is collapsed when the link condition holds
/// (so the mesh stays a closed 2-manifold), keeping the edge's smaller endpoint (by
/// coordinates): every choice is made from the coordinates and the indices, so the result
/// is deterministic. Stops after 12 rounds; what is left is counted in the result. Only
/// the first round (and one after remove_degenerate_faces changed something) runs
/// core::checkMesh on the whole mesh; the others re-check the faces around the collapses
/// (localCheck: the same lists, david's outputs byte-identical, a fraction of the time).
/// The exact mesh with its points rounded to the nearest double (stock frame). Reads the
/// exact values (not the lazy interval, whose midpoint depends on what was evaluated
/// before): the same on every run. Epeck's lazy numbers are not safe to evaluate from two
/// threads, so this runs on the chain's thread and the rest of the rounding on the copy.
ISurface snapshotOf(const ESurface& m)
{
    ISurface s;
    std::vector<std::pair<ESurface::Vertex_index, ISurface::Vertex_index>> v2v;
    CGAL::copy_face_graph(m, s, CGAL::parameters::vertex_to_vertex_output_iterator(std::back_inserter(v2v)));
    for (const auto& [ve, vi] : v2v) {
        // The exact point itself: p.x() would make a lazy number per coordinate (a node
        // and a copy of the rational each); the values are the same.
        const auto& e = CGAL::exact(m.point(ve));
        s.point(vi) = IPoint(CGAL::to_double(e.x()), CGAL::to_double(e.y()), CGAL::to_double(e.z()));
    }
    return s;
}

/// A face by its corners' coordinates (sorted): it names the same triangle across the
/// re-indexing of a repair round.
using FaceKey = std::array<double, 9>;
FaceKey faceKey(const core::Mesh& m, core::Index f)
{
    std::array<std::array<double, 3>, 3> c{};
    const auto idx = m.face(f);
    for (std::size_t k = 0; k < 3; ++k) c[k] = {m.vertices[idx[k]].x(), m.vertices[idx[k]].y(), m.vertices[idx[k]].z()};
    std::sort(c.begin(), c.end());
    FaceKey key{};
    for (std::size_t k = 0; k < 9; ++k) key[k] = c[k / 3][k % 3];
    return key;
}

/// The degenerate and self-intersecting faces of `m` (a triangle mesh) after a repair round
/// whose edge collapses kept vertices at `kept`, given those of the mesh before the round
/// (by FaceKey): a collapse changes only the faces around the kept vertex ("dirty"), so a
/// face pair whose status can have changed has a dirty face, and the other face's closed
/// box overlaps that face's box (core's self-intersection test looks only at such pairs).
/// The sub-mesh of the dirty faces and the faces whose boxes overlap theirs is checked
/// with core::checkMesh (the degenerate-area threshold scaled to the same `minArea` mm^2);
/// every other face keeps its earlier status. Same lists (sorted face indices) as a full
/// check of `m`.
void localCheck(const core::Mesh& m, const std::vector<std::array<double, 3>>& kept, double minArea,
                const std::set<FaceKey>& badDegenerateBefore, const std::set<FaceKey>& badSelfBefore,
                std::vector<core::Index>& degenerateFaces, std::vector<core::Index>& selfFaces)
{
    const std::size_t nf = m.faceCount();
    std::vector<std::array<double, 3>> keptSorted = kept;
    std::sort(keptSorted.begin(), keptSorted.end());
    auto isKept = [&](const Vec3& p) {
        return std::binary_search(keptSorted.begin(), keptSorted.end(), std::array<double, 3>{p.x(), p.y(), p.z()});
    };
    struct Box {
        Vec3 lo, hi;
    };
    auto boxOf = [&](std::size_t f) {
        const auto idx = m.face(f);
        Box b{m.vertices[idx[0]], m.vertices[idx[0]]};
        for (std::size_t k = 1; k < idx.size(); ++k) {
            b.lo = b.lo.cwiseMin(m.vertices[idx[k]]);
            b.hi = b.hi.cwiseMax(m.vertices[idx[k]]);
        }
        return b;
    };
    std::vector<char> inSub(nf, 0);
    std::vector<Box> dirty;
    for (std::size_t f = 0; f < nf; ++f) {
        const auto idx = m.face(f);
        bool d = false;
        for (const auto i : idx) d = d || isKept(m.vertices[i]);
        if (d) {
            inSub[f] = 1;
            dirty.push_back(boxOf(f));
        }
    }
    if (!dirty.empty()) {
        // A uniform hash grid of the dirty boxes (cell: the largest dirty box extent).
        double cell = 0;
        for (const Box& b : dirty) cell = std::max(cell, (b.hi - b.lo).maxCoeff());
        cell = std::max(cell, 1e-6);
        std::map<std::array<long long, 3>, std::vector<std::size_t>> bins;
        auto cellOf = [&](const Vec3& p) {
            return std::array<long long, 3>{static_cast<long long>(std::floor(p.x() / cell)),
                                            static_cast<long long>(std::floor(p.y() / cell)),
                                            static_cast<long long>(std::floor(p.z() / cell))};
        };
        for (std::size_t k = 0; k < dirty.size(); ++k) {
            const auto a = cellOf(dirty[k].lo), b = cellOf(dirty[k].hi);
            for (long long x = a[0]; x <= b[0]; ++x)
                for (long long y = a[1]; y <= b[1]; ++y)
                    for (long long z = a[2]; z <= b[2]; ++z) bins[{x, y, z}].push_back(k);
        }
        for (std::size_t f = 0; f < nf; ++f) {
            if (inSub[f]) continue;
            const Box fb = boxOf(f);
            const auto a = cellOf(fb.lo), b = cellOf(fb.hi);
            bool hit = false;
            for (long long x = a[0]; x <= b[0] && !hit; ++x)
                for (long long y = a[1]; y <= b[1] && !hit; ++y)
                    for (long long z = a[2]; z <= b[2] && !hit; ++z) {
                        const auto it = bins.find({x, y, z});
                        if (it == bins.end()) continue;
                        for (const std::size_t k : it->second) {
                            const Box& d = dirty[k];
                            if ((fb.lo.array() <= d.hi.array()).all() && (d.lo.array() <= fb.hi.array()).all()) {
                                hit = true;
                                break;
                            }
                        }
                    }
            if (hit) inSub[f] = 1;
        }
    }
    // The sub-mesh (shared vertices stay shared) and its check.
    core::Mesh sub;
    std::vector<core::Index> subFace, vmap(m.vertexCount(), std::numeric_limits<core::Index>::max());
    for (std::size_t f = 0; f < nf; ++f) {
        if (!inSub[f]) continue;
        std::array<core::Index, 3> t{};
        const auto idx = m.face(f);
        for (std::size_t k = 0; k < 3; ++k) {
            if (vmap[idx[k]] == std::numeric_limits<core::Index>::max()) vmap[idx[k]] = sub.addVertex(m.vertices[idx[k]]);
            t[k] = vmap[idx[k]];
        }
        sub.addTriangle(t[0], t[1], t[2]);
        subFace.push_back(static_cast<core::Index>(f));
    }
    std::vector<char> isDegenerate(nf, 0), isSelf(nf, 0);
    if (sub.faceCount() > 0) {
        Vec3 lo = sub.vertices[0], hi = sub.vertices[0];
        for (const Vec3& v : sub.vertices) {
            lo = lo.cwiseMin(v);
            hi = hi.cwiseMax(v);
        }
        core::CheckParams cp;
        cp.maxExamples = std::numeric_limits<std::size_t>::max();
        const double diag = (hi - lo).norm();
        cp.degenerateAreaRatio = diag > 0 ? minArea / (diag * diag) : 0.0;
        const core::CheckReport r = core::checkMesh(sub, cp);
        for (const auto f : r.degenerateFaces) isDegenerate[subFace[f]] = 1;
        for (const auto f : r.selfIntersectingFaces) isSelf[subFace[f]] = 1;
    }
    degenerateFaces.clear();
    selfFaces.clear();
    for (std::size_t f = 0; f < nf; ++f) {
        if (!inSub[f] && (!badDegenerateBefore.empty() || !badSelfBefore.empty())) {
            const FaceKey key = faceKey(m, static_cast<core::Index>(f));
            isDegenerate[f] = badDegenerateBefore.count(key) > 0;
            isSelf[f] = badSelfBefore.count(key) > 0;
        }
        if (isDegenerate[f]) degenerateFaces.push_back(static_cast<core::Index>(f));
        if (isSelf[f]) selfFaces.push_back(static_cast<core::Index>(f));
    }
}

/// `s`: snapshotOf(the exact mesh); consumed.
RoundedMesh roundExact(ISurface s, const Eigen::Matrix3d& rot, const Vec3& off)
{
    for (const auto v : s.vertices()) {
        const IPoint& p = s.point(v);
        const Vec3 r = rot * Vec3(p.x(), p.y(), p.z()) + off;
        s.point(v) = IPoint(toFloat(r.x()), toFloat(r.y()), toFloat(r.z()));
    }
    RoundedMesh out;
    auto less = [](const IPoint& a, const IPoint& b) { return CGAL::compare_xyz(a, b) == CGAL::SMALLER; };
    core::CheckParams cp;
    cp.maxExamples = std::numeric_limits<std::size_t>::max();
    core::Mesh cm;
    // The first round checks the whole mesh; a later round re-checks only the faces a
    // collapse can have changed (localCheck), unless remove_degenerate_faces changed the
    // mesh too, which is not tracked: then the whole mesh again.
    std::vector<std::array<double, 3>> keptPoints;  // where the last round's collapses kept a vertex
    std::set<FaceKey> badDegenerate, badSelf;       // the last check's bad faces, by geometry
    bool fullCheck = true;
    double minArea = 0, diag = 0;
    std::set<std::array<double, 6>> flippedAway;  // edges (endpoint coordinates, sorted) a flip removed
    for (int round = 0;; ++round) {
        std::vector<ISurface::Face_index> degenerate;
        PMP::degenerate_faces(s, std::back_inserter(degenerate));
        if (!degenerate.empty()) {
            PMP::remove_degenerate_faces(s);
            fullCheck = true;
        }
        s.collect_garbage();
        // remove_degenerate_faces may place a vertex between others: back onto floats.
        for (const auto v : s.vertices()) {
            const IPoint p = s.point(v);
            s.point(v) = IPoint(toFloat(p.x()), toFloat(p.y()), toFloat(p.z()));
        }
        cm = toCore(s);
        std::vector<core::Index> degenerateFaces, selfFaces;
        if (fullCheck) {
            const core::CheckReport r = core::checkMesh(cm, cp);
            minArea = cp.degenerateAreaRatio * r.diagonal * r.diagonal;
            diag = r.diagonal;
            degenerateFaces = r.degenerateFaces;
            selfFaces = r.selfIntersectingFaces;
            out.nonManifold = r.nonManifoldEdgeCount + r.nonManifoldVertexCount;
            out.boundary = r.boundaryEdgeCount;
        } else {
            localCheck(cm, keptPoints, minArea, badDegenerate, badSelf, degenerateFaces, selfFaces);
        }
        badDegenerate.clear();
        badSelf.clear();
        for (const auto f : degenerateFaces) badDegenerate.insert(faceKey(cm, f));
        for (const auto f : selfFaces) badSelf.insert(faceKey(cm, f));
        fullCheck = false;
        keptPoints.clear();
        const std::vector<core::Index> same = coincidentVertices(cm);
        out.badFaces = degenerateFaces.size() + selfFaces.size();
        out.coincident = same.size();
        if ((out.badFaces == 0 && out.coincident == 0) || round == 12) break;
        // Caps first: a bad face whose apex lies within capTol of its longest edge (rounding
        // moved the apex of an exact sliver, made by two nearly parallel crease lines of
        // different shapes crossing, to the edge's other side: the sliver overlaps its
        // neighbour across that edge). Flipping that edge removes the cap and keeps every
        // vertex where it is: the surface moves by at most the cap's height, where collapsing
        // an edge of the cap (its shortest may be long) would move a vertex by that edge's
        // length (with grid-staggered shapes, 1.2 mm^3 of a box's 42,400). A flip
        // never re-creates an edge a flip removed (no cycles); the bad faces at a flipped quad
        // are not collapsed in the same round (the next round checks them again).
        std::size_t flipped = 0;
        std::vector<char> touched(s.num_vertices(), 0);  // vertices of the flipped quads
        auto edgeKey = [&](ISurface::Vertex_index u, ISurface::Vertex_index w) {
            std::array<double, 3> p{s.point(u).x(), s.point(u).y(), s.point(u).z()};
            std::array<double, 3> q{s.point(w).x(), s.point(w).y(), s.point(w).z()};
            if (q < p) std::swap(p, q);
            return std::array<double, 6>{p[0], p[1], p[2], q[0], q[1], q[2]};
        };
        {
            const double capTol = 1e-5 * diag;
            std::vector<core::Index> bad = degenerateFaces;
            bad.insert(bad.end(), selfFaces.begin(), selfFaces.end());
            std::sort(bad.begin(), bad.end());
            bad.erase(std::unique(bad.begin(), bad.end()), bad.end());
            auto pos = [&](ISurface::Vertex_index v) {
                const IPoint& p = s.point(v);
                return Vec3(p.x(), p.y(), p.z());
            };
            for (const auto fi : bad) {
                const auto h0 = s.halfedge(ISurface::Face_index(fi));
                ISurface::Halfedge_index hl = h0;  // the longest edge (first of equals)
                double best = -1;
                for (const auto h : CGAL::halfedges_around_face(h0, s)) {
                    const double l = (pos(s.target(h)) - pos(s.source(h))).squaredNorm();
                    if (l > best) {
                        best = l;
                        hl = h;
                    }
                }
                const auto a = s.source(hl), b = s.target(hl), cv = s.target(s.next(hl));
                const Vec3 pa = pos(a), pb = pos(b), pc = pos(cv);
                const double len = (pb - pa).norm();
                const double shortest = std::min((pc - pa).norm(), (pc - pb).norm());
                if (len <= 0 || (pb - pa).cross(pc - pa).norm() / len > capTol || shortest <= capTol)
                    continue;  // not a cap (a needle's short edge is collapsed below)
                const auto ho = s.opposite(hl);
                if (s.is_border(ho)) continue;
                const auto d = s.target(s.next(ho));
                if (d == cv || s.degree(a) < 4 || s.degree(b) < 4 || CGAL::halfedge(cv, d, s).second ||
                    flippedAway.count(edgeKey(cv, d)) > 0)  // never back: no flip cycles
                    continue;
                const Vec3 pd = pos(d);
                const Vec3 nRef = (pa - pb).cross(pd - pb);  // the neighbour (b, a, d)
                const Vec3 n1 = (pd - pa).cross(pc - pa);    // new (a, d, c)
                const Vec3 n2 = (pb - pd).cross(pc - pd);    // new (d, b, c)
                if (0.5 * n1.norm() <= 4 * minArea || 0.5 * n2.norm() <= 4 * minArea || n1.dot(nRef) <= 0 ||
                    n2.dot(nRef) <= 0)
                    continue;
                flippedAway.insert(edgeKey(a, b));
                CGAL::Euler::flip_edge(hl, s);
                for (const auto v : {a, b, cv, d}) {
                    touched[static_cast<std::size_t>(v)] = 1;
                    const Vec3 p = pos(v);
                    keptPoints.push_back({p.x(), p.y(), p.z()});
                }
                ++flipped;
            }
        }
        out.collapsedEdges += flipped;
        // Per bad face (or coincident vertex), its edges (its umbrella's) shortest first; the
        // first one whose collapse keeps the mesh a 2-manifold is collapsed.
        std::vector<std::vector<ISurface::Edge_index>> todo;
        auto candidates = [&](ISurface::Halfedge_index h0, bool aroundVertex) {
            std::vector<std::pair<double, ISurface::Edge_index>> c;
            auto consider = [&](ISurface::Halfedge_index h) {
                c.emplace_back(CGAL::squared_distance(s.point(s.source(h)), s.point(s.target(h))), s.edge(h));
            };
            if (aroundVertex)
                for (const auto h : CGAL::halfedges_around_target(h0, s)) consider(h);
            else
                for (const auto h : CGAL::halfedges_around_face(h0, s)) consider(h);
            std::sort(c.begin(), c.end());
            std::vector<ISurface::Edge_index> e;
            for (const auto& [l, ei] : c) e.push_back(ei);
            todo.push_back(std::move(e));
        };
        // Faces at a flipped quad wait for the next round's check (the flip may have cured them).
        auto faceTouched = [&](core::Index f) {
            for (const auto v : CGAL::vertices_around_face(s.halfedge(ISurface::Face_index(f)), s))
                if (touched[static_cast<std::size_t>(v)]) return true;
            return false;
        };
        for (auto f : degenerateFaces)
            if (!faceTouched(f)) candidates(s.halfedge(ISurface::Face_index(f)), false);
        for (auto f : selfFaces)
            if (!faceTouched(f)) candidates(s.halfedge(ISurface::Face_index(f)), false);
        for (auto v : same)
            if (!touched[v]) candidates(s.halfedge(ISurface::Vertex_index(v)), true);
        // A collapse is valid when none of the faces it keeps degenerates or turns over.
        auto collapseOk = [&](ISurface::Halfedge_index h) {  // removes source(h), keeps target(h)
            const auto v0 = s.source(h), v1 = s.target(h);
            const IPoint& p1 = s.point(v1);
            const Vec3 q1(p1.x(), p1.y(), p1.z());
            for (const auto g : CGAL::halfedges_around_target(s.opposite(h), s)) {  // target(g) == v0
                if (s.is_border(g)) continue;
                const auto va = s.source(g), vc = s.target(s.next(g));
                if (va == v1 || vc == v1) continue;  // a face of the collapsed edge: removed
                const IPoint &pa = s.point(va), &pb = s.point(v0), &pc = s.point(vc);
                const Vec3 a(pa.x(), pa.y(), pa.z()), bb(pb.x(), pb.y(), pb.z()), cc(pc.x(), pc.y(), pc.z());
                const Vec3 nOld = (bb - a).cross(cc - a), nNew = (q1 - a).cross(cc - a);
                // A face that was already (nearly) degenerate may stay so (a later collapse
                // removes it); a sound face must neither degenerate nor turn over.
                const bool wasBad = 0.5 * nOld.norm() <= 4 * minArea;
                if (!wasBad && (0.5 * nNew.norm() <= 4 * minArea || nOld.dot(nNew) <= 0)) return false;
            }
            return true;
        };
        std::size_t collapsed = 0;
        for (const auto& list : todo) {
            bool changed = false;
            for (const auto e : list) {
                if (s.is_removed(e)) break;  // its neighbourhood changed: the next round sees it
                {
                    // Two faces glued along all their edges (a pillow) or a vertex of degree
                    // below 3 make the link test loop: leave those alone.
                    const auto h0 = s.halfedge(e), h1 = s.opposite(h0);
                    if (s.is_border(h0) || s.is_border(h1) || s.target(s.next(h0)) == s.target(s.next(h1)) ||
                        s.degree(s.source(h0)) < 3 || s.degree(s.target(h0)) < 3)
                        continue;
                }
                if (!CGAL::Euler::does_satisfy_link_condition(e, s)) continue;
                // Keep the smaller endpoint (by coordinates) if that is valid, else the other.
                ISurface::Halfedge_index h = s.halfedge(e);
                if (less(s.point(s.source(h)), s.point(s.target(h)))) h = s.opposite(h);
                if (!collapseOk(h)) {
                    h = s.opposite(h);
                    if (!collapseOk(h)) continue;
                }
                const IPoint keep = s.point(s.target(h));
                const auto v = CGAL::Euler::collapse_edge(s.edge(h), s);
                s.point(v) = keep;
                keptPoints.push_back({keep.x(), keep.y(), keep.z()});
                ++collapsed;
                changed = true;
                break;
            }
            (void)changed;
        }
        out.collapsedEdges += collapsed;
        if (collapsed == 0 && flipped == 0) break;
    }
    if (out.collapsedEdges > 0) {
        // The local checks do not look at the connectivity: count it on the final mesh.
        core::CheckParams topology = cp;
        topology.selfIntersections = false;
        const core::CheckReport r = core::checkMesh(cm, topology);
        out.nonManifold = r.nonManifoldEdgeCount + r.nonManifoldVertexCount;
        out.boundary = r.boundaryEdgeCount;
    }
    out.mesh = canonical(cm);
    return out;
}

/// Volume (mm^3) of a closed mesh: snapshotOf(an exact mesh), the exact points rounded to
/// double (stock frame), as exactVolume without reading the exact numbers again.
double snapshotVolume(const ISurface& m)
{
    double vol = 0;
    for (const auto f : m.faces()) {
        const auto h = m.halfedge(f);
        const IPoint &a = m.point(m.source(h)), &b = m.point(m.target(h)), &c = m.point(m.target(m.next(h)));
        vol += Vec3(a.x(), a.y(), a.z()).dot(Vec3(b.x(), b.y(), b.z()).cross(Vec3(c.x(), c.y(), c.z())));
    }
    return vol / 6.0;
}

/// Rebuilds the mesh in a canonical order: vertices sorted by their exact coordinates,
/// faces (each starting at its smallest vertex) sorted lexicographically. The
/// corefinement's element order follows its internal visiting order; after this the next
/// operation's input, and every choice made on indices later, depend on the geometry and
/// connectivity only. Returns false (and leaves `m` alone) when the faces cannot be re-added
/// in that order (a vertex shared by two sheets).
bool canonicalizeExact(ESurface& m)
{
    std::vector<ESurface::Vertex_index> verts(m.vertices().begin(), m.vertices().end());
    std::stable_sort(verts.begin(), verts.end(), [&](ESurface::Vertex_index a, ESurface::Vertex_index b) {
        return CGAL::compare_xyz(m.point(a), m.point(b)) == CGAL::SMALLER;
    });
    std::vector<std::uint32_t> rank(m.num_vertices(), 0);
    for (std::size_t i = 0; i < verts.size(); ++i) rank[static_cast<std::size_t>(verts[i])] = static_cast<std::uint32_t>(i);
    std::vector<std::array<std::uint32_t, 3>> tris;
    tris.reserve(m.number_of_faces());
    for (const auto f : m.faces()) {
        std::array<std::uint32_t, 3> t{};
        int k = 0;
        for (const auto v : CGAL::vertices_around_face(m.halfedge(f), m))
            if (k < 3) t[static_cast<std::size_t>(k++)] = rank[static_cast<std::size_t>(v)];
        while (t[0] > t[1] || t[0] > t[2]) t = {t[1], t[2], t[0]};
        tris.push_back(t);
    }
    std::sort(tris.begin(), tris.end());
    ESurface out;
    out.reserve(static_cast<ESurface::size_type>(verts.size()), static_cast<ESurface::size_type>(3 * tris.size() / 2),
                static_cast<ESurface::size_type>(tris.size()));
    for (const auto v : verts) out.add_vertex(m.point(v));
    for (const auto& t : tris)
        if (out.add_face(ESurface::Vertex_index(t[0]), ESurface::Vertex_index(t[1]), ESurface::Vertex_index(t[2])) ==
            ESurface::null_face())
            return false;
    m = std::move(out);
    return true;
}

/// Forces the exact coordinates of every vertex, which also prunes Epeck's lazy DAG.
void settleExact(ESurface& m)
{
    for (const auto v : m.vertices()) {
        CGAL::exact(m.point(v));  // the point's exact value (not one lazy number per coordinate)
    }
}

/// The stock cylinder (stock frame), polygon rotated by half a side so that no vertex lies
/// on the planes y = 0 or z = 0 of the height fields' floors.
core::Mesh stockCylinder(double L, double R, int n)
{
    core::Mesh m;
    for (int k = 0; k < n; ++k) {
        const double t = 2 * std::numbers::pi * (k + 0.5) / n;
        m.addVertex({0.0, R * std::cos(t), R * std::sin(t)});
        m.addVertex({L, R * std::cos(t), R * std::sin(t)});
    }
    const core::Index c0 = m.addVertex({0.0, 0.0, 0.0}), c1 = m.addVertex({L, 0.0, 0.0});
    for (int k = 0; k < n; ++k) {
        const auto a0 = static_cast<core::Index>(2 * k), a1 = a0 + 1;
        const auto b0 = static_cast<core::Index>(2 * ((k + 1) % n)), b1 = b0 + 1;
        m.addTriangle(a0, b0, b1);  // outward normals
        m.addTriangle(a0, b1, a1);
        m.addTriangle(c0, b0, a0);
        m.addTriangle(c1, a1, b1);
    }
    return m;
}

/// A grid of nodes in a setup frame's XY plane.
struct Grid {
    double x0 = 0, y0 = 0, cell = 1;
    int nx = 0, ny = 0;
    std::size_t at(int i, int j) const { return static_cast<std::size_t>(j) * nx + i; }
    std::size_t size() const { return static_cast<std::size_t>(nx) * ny; }
};

enum : signed char { kAir = 0, kDone = 1, kLater = 2 };

/// Everything one embedded shape needs.
struct HeightInput {
    Eigen::Matrix3d rot;           // stock -> setup
    Vec3 off;
    std::vector<signed char> faceClass;  // kDone / kLater per model face
    double airFloor = 0;           // z of the free air columns
    bool clearAir = true;
    double zLow = 0, zHigh = 0;    // the solid's bottom and the "keep everything" height
    std::vector<double> keep;      // per node: H >= keep (may be empty)
};

struct HeightField {
    Grid grid;
    std::vector<double> M;          // model top per node (-inf: air)
    std::vector<signed char> cls;
    std::vector<double> H;          // the embedding, before the mesh's dilation
    /// H at a point (the largest of the 4 surrounding nodes: conservative).
    double at(double x, double y) const
    {
        const double fx = (x - grid.x0) / grid.cell, fy = (y - grid.y0) / grid.cell;
        const int i = std::clamp(static_cast<int>(std::floor(fx)), 0, grid.nx - 2);
        const int j = std::clamp(static_cast<int>(std::floor(fy)), 0, grid.ny - 2);
        return std::max({H[grid.at(i, j)], H[grid.at(i + 1, j)], H[grid.at(i, j + 1)], H[grid.at(i + 1, j + 1)]});
    }
};

/// Offsets (di, dj) of the grid nodes within `radius` mm, with their distance.
struct Offset {
    int di, dj;
    double dist;
};
std::vector<Offset> disk(double radius, double cell)
{
    std::vector<Offset> out;
    const int r = static_cast<int>(std::floor(radius / cell + 1e-9));
    for (int dj = -r; dj <= r; ++dj)
        for (int di = -r; di <= r; ++di) {
            const double d = std::hypot(di, dj) * cell;
            if (d <= radius + 1e-9) out.push_back({di, dj, d});
        }
    return out;
}

/// Per node: min over the disk of value[q] + addDist * |p - q| (nodes off the grid and
/// +inf values ignored), by trying every offset.
std::vector<double> minFilterDirect(const Grid& g, const std::vector<double>& value, const std::vector<Offset>& offs,
                                    double addDist)
{
    std::vector<double> out(g.size(), kInf);
    tbb::parallel_for(0, g.ny, [&](int j) {
        for (int i = 0; i < g.nx; ++i) {
            double best = kInf;
            for (const auto& o : offs) {
                const int a = i + o.di, b = j + o.dj;
                if (a < 0 || b < 0 || a >= g.nx || b >= g.ny) continue;
                const double v = value[g.at(a, b)];
                if (v == kInf) continue;
                best = std::min(best, v + addDist * o.dist);
            }
            out[g.at(i, j)] = best;
        }
    });
    return out;
}

/// Row half-widths of an offset set: w[dj + r] = w such that the offsets of row dj are
/// exactly di = -w..w (-1: the row is empty), r the largest |dj|. Empty when some row is
/// not such an interval (then the rows cannot be filtered as windows).
std::vector<int> rowHalfWidths(const std::vector<Offset>& offs, int& r)
{
    r = 0;
    for (const auto& o : offs) r = std::max(r, std::abs(o.dj));
    std::vector<int> w(static_cast<std::size_t>(2 * r + 1), -1), count(w.size(), 0);
    for (const auto& o : offs) {
        const auto k = static_cast<std::size_t>(o.dj + r);
        w[k] = std::max(w[k], std::abs(o.di));
        ++count[k];
    }
    for (std::size_t k = 0; k < w.size(); ++k)
        if (w[k] >= 0 && count[k] != 2 * w[k] + 1) return {};
    return w;
}

/// Per node: min over the disk of value[q] + addDist * |p - q| (nodes off the grid and +inf
/// values ignored). With addDist = 0 (a plain erosion by the disk) the disk is taken row by
/// row: each row of offsets dj is a window di = -w..w, so the minimum is that over the rows
/// of the horizontal window minima, each computed for all nodes in O(1) per node (van Herk
/// / Gil-Werman: block prefix and suffix minima). O(r) per node instead of O(r^2); the same
/// values as trying every offset (only minima are taken, no arithmetic).
std::vector<double> minFilter(const Grid& g, const std::vector<double>& value, const std::vector<Offset>& offs,
                              double addDist)
{
    int r = 0;
    const std::vector<int> w = addDist == 0 ? rowHalfWidths(offs, r) : std::vector<int>{};
    if (w.empty()) return minFilterDirect(g, value, offs, addDist);
    std::vector<int> widths;
    for (const int x : w)
        if (x >= 0) widths.push_back(x);
    std::sort(widths.begin(), widths.end());
    widths.erase(std::unique(widths.begin(), widths.end()), widths.end());
    // hmin[k][node]: min of value over the row window [i - widths[k], i + widths[k]].
    std::vector<std::vector<double>> hmin(widths.size(), std::vector<double>(g.size(), kInf));
    tbb::parallel_for(0, g.ny, [&](int j) {
        std::vector<double> x, pre, suf;
        for (std::size_t k = 0; k < widths.size(); ++k) {
            const int ww = widths[k], len = 2 * ww + 1;
            const int m = g.nx + 2 * ww;  // the row padded with +inf on both sides
            x.assign(static_cast<std::size_t>(m), kInf);
            for (int i = 0; i < g.nx; ++i) x[static_cast<std::size_t>(i + ww)] = value[g.at(i, j)];
            pre.resize(x.size());
            suf.resize(x.size());
            for (int t = 0; t < m; ++t)
                pre[static_cast<std::size_t>(t)] =
                    t % len == 0 ? x[static_cast<std::size_t>(t)]
                                 : std::min(pre[static_cast<std::size_t>(t - 1)], x[static_cast<std::size_t>(t)]);
            for (int t = m - 1; t >= 0; --t)
                suf[static_cast<std::size_t>(t)] =
                    (t + 1) % len == 0 || t == m - 1
                        ? x[static_cast<std::size_t>(t)]
                        : std::min(suf[static_cast<std::size_t>(t + 1)], x[static_cast<std::size_t>(t)]);
            // Window of node i: padded [i, i + len - 1].
            for (int i = 0; i < g.nx; ++i)
                hmin[k][g.at(i, j)] =
                    std::min(suf[static_cast<std::size_t>(i)], pre[static_cast<std::size_t>(i + len - 1)]);
        }
    });
    std::vector<std::size_t> rowWidth(w.size(), 0);
    for (std::size_t d = 0; d < w.size(); ++d)
        if (w[d] >= 0)
            rowWidth[d] = static_cast<std::size_t>(std::lower_bound(widths.begin(), widths.end(), w[d]) - widths.begin());
    std::vector<double> out(g.size(), kInf);
    tbb::parallel_for(0, g.ny, [&](int j) {
        for (int dj = -r; dj <= r; ++dj) {
            const auto d = static_cast<std::size_t>(dj + r);
            const int b = j + dj;
            if (w[d] < 0 || b < 0 || b >= g.ny) continue;
            const std::vector<double>& hk = hmin[rowWidth[d]];
            for (int i = 0; i < g.nx; ++i) out[g.at(i, j)] = std::min(out[g.at(i, j)], hk[g.at(i, b)]);
        }
    });
    return out;
}

/// The height field of one setup (see the header for the construction).
HeightField embed(const core::Mesh& model, const HeightInput& in, const Grid& grid, const FabricationParams& p)
{
    HeightField hf;
    hf.grid = grid;
    const std::size_t N = grid.size();
    hf.M.assign(N, -kInf);
    hf.cls.assign(N, kAir);
    std::vector<Vec3> v(model.vertexCount());
    for (std::size_t i = 0; i < v.size(); ++i) v[i] = in.rot * model.vertices[i] + in.off;
    // Top envelope of the model's triangles along +Z at the nodes (ties: the lower face id,
    // as faces are visited in order and only a strictly higher z replaces).
    for (std::size_t f = 0; f < model.faceCount(); ++f) {
        const auto idx = model.face(f);
        for (std::size_t k = 1; k + 1 < idx.size(); ++k) {
            const Vec3 &a = v[idx[0]], &b = v[idx[k]], &c = v[idx[k + 1]];
            const double det = (b.x() - a.x()) * (c.y() - a.y()) - (c.x() - a.x()) * (b.y() - a.y());
            if (std::abs(det) < 1e-14) continue;  // seen edge-on
            const double xmin = std::min({a.x(), b.x(), c.x()}), xmax = std::max({a.x(), b.x(), c.x()});
            const double ymin = std::min({a.y(), b.y(), c.y()}), ymax = std::max({a.y(), b.y(), c.y()});
            const int i0 = std::max(0, static_cast<int>(std::ceil((xmin - grid.x0) / grid.cell - 1e-9)));
            const int i1 = std::min(grid.nx - 1, static_cast<int>(std::floor((xmax - grid.x0) / grid.cell + 1e-9)));
            const int j0 = std::max(0, static_cast<int>(std::ceil((ymin - grid.y0) / grid.cell - 1e-9)));
            const int j1 = std::min(grid.ny - 1, static_cast<int>(std::floor((ymax - grid.y0) / grid.cell + 1e-9)));
            for (int j = j0; j <= j1; ++j)
                for (int i = i0; i <= i1; ++i) {
                    const double x = grid.x0 + i * grid.cell, y = grid.y0 + j * grid.cell;
                    const double l1 = ((x - a.x()) * (c.y() - a.y()) - (c.x() - a.x()) * (y - a.y())) / det;
                    const double l2 = ((b.x() - a.x()) * (y - a.y()) - (x - a.x()) * (b.y() - a.y())) / det;
                    const double l0 = 1 - l1 - l2;
                    constexpr double eps = -1e-9;
                    if (l0 < eps || l1 < eps || l2 < eps) continue;
                    const double z = l0 * a.z() + l1 * b.z() + l2 * c.z();
                    const std::size_t n = grid.at(i, j);
                    if (z > hf.M[n]) {
                        hf.M[n] = z;
                        hf.cls[n] = in.faceClass[f];
                    }
                }
        }
    }
    // Free columns and their base heights.
    std::vector<double> base(N, kInf);
    std::vector<double> laterNear;
    if (in.clearAir) {
        std::vector<double> later(N, kInf);
        for (std::size_t n = 0; n < N; ++n)
            if (hf.cls[n] == kLater) later[n] = 0;
        laterNear = minFilter(grid, later, disk(p.protectMargin, grid.cell), 0.0);
    }
    for (std::size_t n = 0; n < N; ++n) {
        if (hf.cls[n] == kDone) base[n] = hf.M[n];
        else if (hf.cls[n] == kAir && in.clearAir && laterNear[n] == kInf) base[n] = in.airFloor;
    }
    // Tilted band (cot of the wall angle per mm), then the steps.
    const double cotW = 1.0 / std::tan(p.wallAngle * kDeg);
    std::vector<double> S = minFilter(grid, base, disk(p.firstLayerOffset, grid.cell), cotW);
    double minBase = kInf;
    for (double b : base) minBase = std::min(minBase, b);
    if (minBase < kInf) {
        const double band = p.firstLayerOffset * cotW;
        std::vector<double> E = minFilter(grid, base, disk(p.firstLayerOffset + p.stepWidth, grid.cell), 0.0);
        const auto stepDisk = disk(p.stepWidth, grid.cell);
        for (int step = 1; band + step * p.stepHeight + minBase < in.zHigh; ++step) {
            if (step > 1) E = minFilter(grid, E, stepDisk, 0.0);
            const double rise = band + step * p.stepHeight;
            for (std::size_t n = 0; n < N; ++n) S[n] = std::min(S[n], E[n] + rise);
        }
    }
    hf.H.resize(N);
    for (std::size_t n = 0; n < N; ++n) {
        double h = std::max(hf.M[n], S[n]);
        if (!in.keep.empty()) h = std::max(h, in.keep[n]);
        hf.H[n] = h;
    }
    return hf;
}

/// The closed solid below the height field (setup frame), top vertices at
/// max(H, M of the 8 neighbours) clamped to [zLow + 1, zHigh].
///
/// The top is the grid's triangulation (each cell split along its (i, j)-(i+1, j+1)
/// diagonal) with the horizontal parts merged: a *flat* cell has its four corners at one
/// height; a node whose four cells are all flat (and is not on the grid's border) is left
/// out; per row of cells, each run of flat cells becomes one strip polygon between the
/// kept nodes of its lower and upper rows, triangulated by zipping the two chains (every
/// triangle has two nodes on one row and one on the other: none is degenerate, and every
/// kept node on a run's rows is a vertex of the strip, so the strips of neighbouring rows
/// share their vertices: no T-junction). The solid is the same point set as the full
/// triangulation; the floors, treads and kept slabs, most of the grid, shrink to a few
/// triangles per row (the booleans' cost follows the triangle count).
core::Mesh shapeMesh(const HeightField& hf, double zLow, double zHigh)
{
    const Grid& g = hf.grid;
    std::vector<double> h(g.size());
    for (int j = 0; j < g.ny; ++j)
        for (int i = 0; i < g.nx; ++i) {
            double v = hf.H[g.at(i, j)];
            for (int dj = -1; dj <= 1; ++dj)
                for (int di = -1; di <= 1; ++di) {
                    const int a = i + di, b = j + dj;
                    if (a >= 0 && b >= 0 && a < g.nx && b < g.ny) v = std::max(v, hf.M[g.at(a, b)]);
                }
            h[g.at(i, j)] = std::clamp(v, zLow + 1.0, zHigh);
        }
    const int cx = g.nx - 1, cy = g.ny - 1;  // cells
    std::vector<char> flat(static_cast<std::size_t>(cx) * static_cast<std::size_t>(cy), 0);
    auto cellAt = [&](int i, int j) { return static_cast<std::size_t>(j) * static_cast<std::size_t>(cx) + static_cast<std::size_t>(i); };
    for (int j = 0; j < cy; ++j)
        for (int i = 0; i < cx; ++i) {
            const double z = h[g.at(i, j)];
            flat[cellAt(i, j)] = h[g.at(i + 1, j)] == z && h[g.at(i, j + 1)] == z && h[g.at(i + 1, j + 1)] == z;
        }
    constexpr core::Index kNone = std::numeric_limits<core::Index>::max();
    std::vector<core::Index> vid(g.size(), kNone);
    core::Mesh m;
    for (int j = 0; j < g.ny; ++j)
        for (int i = 0; i < g.nx; ++i) {
            const bool inner = i > 0 && j > 0 && i < cx && j < cy;
            if (inner && flat[cellAt(i - 1, j - 1)] && flat[cellAt(i, j - 1)] && flat[cellAt(i - 1, j)] && flat[cellAt(i, j)])
                continue;
            vid[g.at(i, j)] = m.addVertex({g.x0 + i * g.cell, g.y0 + j * g.cell, h[g.at(i, j)]});
        }
    auto top = [&](int i, int j) { return vid[g.at(i, j)]; };
    std::vector<core::Index> lower, upper;
    for (int j = 0; j < cy; ++j)
        for (int i = 0; i < cx;) {
            if (!flat[cellAt(i, j)]) {
                m.addTriangle(top(i, j), top(i + 1, j), top(i + 1, j + 1));
                m.addTriangle(top(i, j), top(i + 1, j + 1), top(i, j + 1));
                ++i;
                continue;
            }
            int e = i;
            while (e < cx && flat[cellAt(e, j)]) ++e;  // cells [i, e) flat; nodes i and e are kept
            lower.clear();
            upper.clear();
            for (int k = i; k <= e; ++k) {
                if (top(k, j) != kNone) lower.push_back(top(k, j));
                if (top(k, j + 1) != kNone) upper.push_back(top(k, j + 1));
            }
            // Zip: advance along the chain whose next node has the smaller x (ties: lower).
            std::size_t a = 0, b = 0;
            while (a + 1 < lower.size() || b + 1 < upper.size()) {
                const bool advanceLower =
                    b + 1 >= upper.size() ||
                    (a + 1 < lower.size() && m.vertices[lower[a + 1]].x() <= m.vertices[upper[b + 1]].x());
                if (advanceLower) {
                    m.addTriangle(lower[a], lower[a + 1], upper[b]);
                    ++a;
                } else {
                    m.addTriangle(lower[a], upper[b + 1], upper[b]);
                    ++b;
                }
            }
            i = e;
        }
    // Boundary loop, counter-clockwise seen from +Z.
    std::vector<std::pair<int, int>> loop;
    for (int i = 0; i < g.nx - 1; ++i) loop.emplace_back(i, 0);
    for (int j = 0; j < g.ny - 1; ++j) loop.emplace_back(g.nx - 1, j);
    for (int i = g.nx - 1; i > 0; --i) loop.emplace_back(i, g.ny - 1);
    for (int j = g.ny - 1; j > 0; --j) loop.emplace_back(0, j);
    std::vector<core::Index> bottom(loop.size());
    for (std::size_t k = 0; k < loop.size(); ++k)
        bottom[k] = m.addVertex({g.x0 + loop[k].first * g.cell, g.y0 + loop[k].second * g.cell, zLow});
    const core::Index centre =
        m.addVertex({g.x0 + 0.5 * (g.nx - 1) * g.cell, g.y0 + 0.5 * (g.ny - 1) * g.cell, zLow});
    for (std::size_t k = 0; k < loop.size(); ++k) {
        const std::size_t l = (k + 1) % loop.size();
        const core::Index tp = top(loop[k].first, loop[k].second), tq = top(loop[l].first, loop[l].second);
        m.addTriangle(bottom[k], bottom[l], tq);
        m.addTriangle(bottom[k], tq, tp);
        m.addTriangle(centre, bottom[l], bottom[k]);
    }
    return m;
}

/// mm that the air clearing goes past the plane where the opposite setup's clearing stops
/// (the rotation-axis plane for the sides, the mid length for the ends). With the floors
/// exactly on those planes, every side setup's floor contains the rotation axis: where the
/// axis runs through air (a hole, a gap between ears), the material that the floors leave
/// is a wedge whose edge is the axis, and the next setup's floor through the same line cuts
/// it down to a segment or to two wedges touching along the axis; two opposite setups (or
/// the two ends) leave a sheet of no thickness. The exact intersection of such solids is
/// not a 2-manifold and the boolean fails (kitten: side-a087; 3holes: side-a186). Clearing
/// a little past the plane makes the removals overlap instead of touching: air far
/// from every later chart comes off completely, and the model is never reached (air
/// columns miss it, and H >= M). A quarter cell: far above the float rounding of the
/// outputs, below the grid's tolerance; reachedArea ignores reaches this shallow (the strip
/// of a vertical face that the overlap grazes beside the model is not a conflict).
double clearOverlap(const FabricationParams& p) { return 0.25 * p.resolution; }

/// One setup to build: its frame, charts, classes.
struct SetupPlan {
    FabricationSetup::Kind kind = FabricationSetup::Kind::Side;
    double aDeg = 0;
    Eigen::Matrix3d rot = Eigen::Matrix3d::Identity();
    Vec3 off = Vec3::Zero();
    std::vector<int> chartIndex;       // indices into plan.charts
    std::vector<std::uint32_t> faces;  // model faces of those charts
};

struct Context {
    const JobPlan& plan;
    const FabricationParams& params;
    core::Mesh model;                 // stock frame
    double L = 0, R = 0;
    double xMin = 0, xMax = 0;
    std::vector<Vec3> centroid, normal;
    std::vector<double> area;
};

Grid sideGrid(const Context& c)
{
    Grid g;
    g.cell = c.params.resolution;
    g.x0 = -1.0;
    g.y0 = -(c.R + 1.0);
    g.nx = static_cast<int>(std::ceil((c.L + 2.0) / g.cell)) + 1;
    g.ny = static_cast<int>(std::ceil((2 * c.R + 2.0) / g.cell)) + 1;
    return g;
}

Grid endGrid(const Context& c)
{
    Grid g;
    g.cell = c.params.resolution;
    g.x0 = g.y0 = -(c.R + 1.0);
    g.nx = g.ny = static_cast<int>(std::ceil((2 * c.R + 2.0) / g.cell)) + 1;
    return g;
}

/// keep(p) of a side setup: the chuck/tail-stock slabs beyond the model and the end
/// regions extruded along the axis to the stock's end faces (seed Fig. A.3a).
std::vector<double> sideKeep(const Context& c, const SetupPlan& s, const Grid& g, double zHigh)
{
    std::vector<double> keep(g.size(), -kInf);
    std::vector<double> bottomTop(g.size(), -kInf), topTop(g.size(), -kInf);
    std::vector<Vec3> v(c.model.vertexCount());
    for (std::size_t i = 0; i < v.size(); ++i) v[i] = s.rot * c.model.vertices[i] + s.off;
    // The end regions' top envelope per node, then a suffix (bottom: towards x = 0) or
    // prefix (top: towards x = L) maximum along x.
    // One pass per end region.
    for (int endKind = 1; endKind <= 2; ++endKind) {
        std::vector<double>& env = endKind == 1 ? bottomTop : topTop;
        for (std::size_t f = 0; f < c.model.faceCount(); ++f) {
            const auto kind = c.plan.charts[static_cast<std::size_t>(c.plan.faceChart[f])].kind;
            if (kind != (endKind == 1 ? JobPlan::ChartInfo::Kind::Bottom : JobPlan::ChartInfo::Kind::Top)) continue;
            const auto idx = c.model.face(f);
            for (std::size_t k = 1; k + 1 < idx.size(); ++k) {
                const Vec3 &a = v[idx[0]], &b = v[idx[k]], &cc = v[idx[k + 1]];
                // Conservative: the triangle's highest z over its bounding box of nodes
                // (the prism only needs an upper bound of the region's top per column).
                const double zt = std::max({a.z(), b.z(), cc.z()});
                const double xmin = std::min({a.x(), b.x(), cc.x()}), xmax = std::max({a.x(), b.x(), cc.x()});
                const double ymin = std::min({a.y(), b.y(), cc.y()}), ymax = std::max({a.y(), b.y(), cc.y()});
                const int i0 = std::max(0, static_cast<int>(std::floor((xmin - g.x0) / g.cell)));
                const int i1 = std::min(g.nx - 1, static_cast<int>(std::ceil((xmax - g.x0) / g.cell)));
                const int j0 = std::max(0, static_cast<int>(std::floor((ymin - g.y0) / g.cell)));
                const int j1 = std::min(g.ny - 1, static_cast<int>(std::ceil((ymax - g.y0) / g.cell)));
                for (int j = j0; j <= j1; ++j)
                    for (int i = i0; i <= i1; ++i) env[g.at(i, j)] = std::max(env[g.at(i, j)], zt);
            }
        }
    }
    for (int j = 0; j < g.ny; ++j) {
        double run = -kInf;
        for (int i = g.nx - 1; i >= 0; --i) {
            run = std::max(run, bottomTop[g.at(i, j)]);
            keep[g.at(i, j)] = std::max(keep[g.at(i, j)], run);
        }
        run = -kInf;
        for (int i = 0; i < g.nx; ++i) {
            run = std::max(run, topTop[g.at(i, j)]);
            keep[g.at(i, j)] = std::max(keep[g.at(i, j)], run);
        }
        for (int i = 0; i < g.nx; ++i) {
            const double x = g.x0 + i * g.cell;
            // Beyond the model's ends: the clamped stock stays.
            if (x < c.xMin - 1e-9 || x > c.xMax + 1e-9) keep[g.at(i, j)] = zHigh;
        }
    }
    return keep;
}

/// Classes of the model faces for a setup: its charts and the done ones kDone, others kLater.
std::vector<signed char> classesFor(const Context& c, const std::vector<char>& doneChart)
{
    std::vector<signed char> cls(c.model.faceCount(), kLater);
    for (std::size_t f = 0; f < cls.size(); ++f)
        if (doneChart[static_cast<std::size_t>(c.plan.faceChart[f])]) cls[f] = kDone;
    return cls;
}

/// Area of the faces in `faces` whose outward nudge (one cell) lies in the setup's removed
/// region deeper than clearOverlap.
double reachedArea(const Context& c, const SetupPlan& s, const HeightField& hf, const std::vector<std::uint32_t>& faces,
                   std::vector<char>* mark)
{
    const double eps = hf.grid.cell;
    double sum = 0;
    for (auto f : faces) {
        if (c.area[f] <= 0) continue;
        const Vec3 q = s.rot * (c.centroid[f] + eps * c.normal[f]) + s.off;
        if (q.z() > hf.at(q.x(), q.y()) + clearOverlap(c.params) + 1e-9) {
            if (mark) {
                if ((*mark)[f]) continue;
                (*mark)[f] = 1;
            }
            sum += c.area[f];
        }
    }
    return sum;
}

void validatePlan(const JobPlan& plan)
{
    validateStock(plan.stock);
    plan.model.validate("fabrication model");
    if (plan.model.empty()) throw core::InputError("fabrication: the plan's model has no faces");
    if (plan.faceChart.size() != plan.model.faceCount())
        throw core::InputError("fabrication: the plan's chart labels (" + std::to_string(plan.faceChart.size()) +
                               ") do not match its model (" + std::to_string(plan.model.faceCount()) + " faces)");
    for (std::size_t f = 0; f < plan.faceChart.size(); ++f)
        if (plan.faceChart[f] < 0 || static_cast<std::size_t>(plan.faceChart[f]) >= plan.charts.size())
            throw core::InputError("fabrication: face " + std::to_string(f) + " has chart index " +
                                   std::to_string(plan.faceChart[f]) + ", the plan has " +
                                   std::to_string(plan.charts.size()) + " charts");
    if (!plan.axis.allFinite() || plan.axis.norm() < 1e-12)
        throw core::InputError("fabrication: the plan's rotation axis is zero or not finite");
    const Vec3 a = plan.axis.normalized();
    int sides = 0;
    for (const auto& ch : plan.charts) {
        if (ch.kind != JobPlan::ChartInfo::Kind::Side) continue;
        ++sides;
        if (!ch.travel.allFinite() || std::abs(ch.travel.norm() - 1.0) > 1e-6 || std::abs(ch.travel.dot(a)) > 1e-6)
            throw core::InputError("fabrication: side chart " + std::to_string(ch.id) +
                                   " has a travel direction that is not a unit vector orthogonal to the rotation axis");
    }
    if (sides == 0) throw core::InputError("fabrication: the plan has no side chart to mill");
}

} // namespace

Fabrication runFabrication(const JobPlan& plan, const FabricationParams& params, core::Progress& progress)
{
    fabricationParamTable().validate(params, "fabrication");
    validatePlan(plan);
    progress.report(0.0, "fabrication order");

    Context c{plan, params, plan.model, plan.stock.length, plan.stock.diameter / 2, 0, 0, {}, {}, {}};
    Eigen::Matrix3d Rs;
    {
        const Vec3 a = plan.axis.normalized();
        const Vec3 u = referencePerpendicular(a);
        Rs.row(0) = a.transpose();
        Rs.row(1) = u.transpose();
        Rs.row(2) = a.cross(u).transpose();
        for (auto& v : c.model.vertices) v = Rs * (v - plan.stockCentre) + Vec3(c.L / 2, 0, 0);
    }
    c.xMin = kInf;
    c.xMax = -kInf;
    for (std::size_t f = 0; f < c.model.faceCount(); ++f)
        for (auto i : c.model.face(f)) {
            const Vec3& p = c.model.vertices[i];
            c.xMin = std::min(c.xMin, p.x());
            c.xMax = std::max(c.xMax, p.x());
            const double r = std::hypot(p.y(), p.z());
            if (p.x() < -1e-6 || p.x() > c.L + 1e-6 || r > c.R + 1e-6)
                throw core::InputError("fabrication: model vertex " + std::to_string(i) + " lies outside the stock Ø" +
                                       fmt(plan.stock.diameter, 1) + " x " + fmt(c.L, 1) + " mm (x = " + fmt(p.x()) +
                                       " mm, radius " + fmt(r) + " mm): the plan is not for this stock");
        }
    const std::size_t F = c.model.faceCount();
    c.centroid.resize(F);
    c.normal.resize(F);
    c.area.resize(F);
    for (std::size_t f = 0; f < F; ++f) {
        const auto idx = c.model.face(f);
        Vec3 s = Vec3::Zero();
        for (auto i : idx) s += c.model.vertices[i];
        c.centroid[f] = s / static_cast<double>(idx.size());
        const Vec3 va = c.model.faceVectorArea(f);
        c.area[f] = va.norm();
        c.normal[f] = c.area[f] > 0 ? Vec3(va / c.area[f]) : Vec3::Zero();
    }

    // Side setups: side charts grouped by milling direction, one A index each (as job.cpp).
    std::vector<SetupPlan> sides;
    {
        std::map<std::pair<long long, long long>, std::size_t> byDir;
        for (std::size_t ci = 0; ci < plan.charts.size(); ++ci) {
            const auto& ch = plan.charts[ci];
            if (ch.kind != JobPlan::ChartInfo::Kind::Side) continue;
            const Vec3 d = Rs * ch.travel;
            const Vec3 e = -d;
            double a = 90.0 - std::atan2(e.z(), e.y()) / kDeg;  // Rx(A) e = +Z
            a = std::fmod(a, 360.0);
            if (a < 0) a += 360.0;
            a = std::round(a * 1e6) / 1e6;
            if (a >= 360.0) a -= 360.0;
            const auto key = std::make_pair(std::llround(d.y() * 1e9), std::llround(d.z() * 1e9));
            auto it = byDir.find(key);
            if (it == byDir.end()) {
                SetupPlan s;
                s.aDeg = a;
                s.rot = rotX(a);
                it = byDir.emplace(key, sides.size()).first;
                sides.push_back(std::move(s));
            }
            sides[it->second].chartIndex.push_back(static_cast<int>(ci));
        }
        for (std::size_t f = 0; f < F; ++f)
            for (auto& s : sides)
                if (std::find(s.chartIndex.begin(), s.chartIndex.end(), plan.faceChart[f]) != s.chartIndex.end())
                    s.faces.push_back(static_cast<std::uint32_t>(f));
    }
    const std::size_t n = sides.size();
    const Grid sg = sideGrid(c);
    const double sideLow = -(c.R + 2.0), sideHigh = c.R + 2.0;
    std::vector<std::vector<double>> keeps(n);
    for (std::size_t k = 0; k < n; ++k) keeps[k] = sideKeep(c, sides[k], sg, sideHigh);

    auto sideInput = [&](std::size_t k, const std::vector<char>& done) {
        HeightInput hi;
        hi.rot = sides[k].rot;
        hi.off = sides[k].off;
        hi.faceClass = classesFor(c, done);
        hi.airFloor = -clearOverlap(params);
        hi.clearAir = params.clearAir;
        hi.zLow = sideLow;
        hi.zHigh = sideHigh;
        hi.keep = keeps[k];
        return hi;
    };

    // Conflict matrix (eq. A.7): each side setup embedded on its own (only its charts done);
    // M(c, d) = area of d's faces that c's removal reaches.
    std::vector<std::vector<double>> M(n, std::vector<double>(n, 0.0));
    for (std::size_t a = 0; a < n; ++a) {
        std::vector<char> done(plan.charts.size(), 0);
        for (int ci : sides[a].chartIndex) done[static_cast<std::size_t>(ci)] = 1;
        const HeightField hf = embed(c.model, sideInput(a, done), sg, params);
        for (std::size_t d = 0; d < n; ++d)
            if (d != a) M[a][d] = reachedArea(c, sides[a], hf, sides[d].faces, nullptr);
        progress.report(0.25 * double(a + 1) / double(n), "fabrication order");
    }
    // Greedy order (eq. A.9); ties: the largest sum of M(d, c) (seed A.3.5), then the index.
    const std::vector<std::size_t> order = greedyConflictOrder(M);
    Fabrication fab;
    fab.conflict.assign(n, std::vector<double>(n, 0.0));
    for (std::size_t i = 0; i < n; ++i)
        for (std::size_t j = 0; j < n; ++j) {
            fab.conflict[i][j] = M[order[i]][order[j]];
            if (j > i) fab.orderCost += M[order[i]][order[j]];
        }

    // The chain of exact booleans, in the stock frame.
    ESurface current = toExact(stockCylinder(c.L, c.R, params.stockSegments));
    std::vector<char> done(plan.charts.size(), 0);
    std::vector<char> reachedMark(F, 0);
    auto chartIds = [&](const std::vector<int>& idx) {
        std::vector<int> ids;
        for (int ci : idx) ids.push_back(plan.charts[static_cast<std::size_t>(ci)].id);
        std::sort(ids.begin(), ids.end());
        return ids;
    };
    // Rounding the outputs to float and repairing them (roundExact) depends only on an
    // exact mesh's snapshot, not on the chain: it runs in TBB tasks beside the next
    // booleans. Each task writes its own slot; the slots go into the setups, and their
    // warnings into fab.warnings, in milling order after the chain (deterministic).
    struct Pending {
        std::string name;
        Eigen::Matrix3d rot;
        Vec3 off;
        ISurface stockSnap, targetSnap;
        RoundedMesh stock, target;
        bool canonical = true;
    };
    std::deque<Pending> pending;  // one per setup, in milling order (stable addresses)
    tbb::task_group rounding;
    struct WaitGuard {  // a throw (cancel, failed boolean) must not leave tasks running
        tbb::task_group& g;
        ~WaitGuard()
        {
            g.cancel();
            try {
                g.wait();
            } catch (...) {  // the exception already on its way is the one to report
            }
        }
    } waitGuard{rounding};
    ISurface currentSnap = snapshotOf(current);
    double currentVolume = snapshotVolume(currentSnap);
    auto intersectStep = [&](const std::string& name, const core::Mesh& shapeSetup, const Eigen::Matrix3d& rot,
                             const Vec3& off, FabricationSetup& out) {
        // The shape into the stock frame (doubles: it is an input), then current ∩ shape.
        core::Mesh shapeStock = shapeSetup;
        for (auto& v : shapeStock.vertices) v = rot.transpose() * (v - off);
        ESurface shape = toExact(shapeStock);
        ESurface result;
        // The 2D triangulations inside the corefinement locate points with a stochastic
        // walk on CGAL's default (time-seeded, thread-local) generator; on the grid's
        // cocircular points that choice shows in the output. A fixed seed per operation
        // makes the meshes the same on every run.
        CGAL::get_default_random() = CGAL::Random(20211);
        Pending& pd = pending.emplace_back();
        pd.name = name;
        pd.rot = rot;
        pd.off = off;
        // The stock before the corefinement refines it: the previous target, canonical.
        pd.stockSnap = currentSnap;
        rounding.run([&pd] { pd.stock = roundExact(std::move(pd.stockSnap), pd.rot, pd.off); });
        const double stockVolume = currentVolume;
        const bool ok = PMP::corefine_and_compute_intersection(current, shape, result);
        if (!ok || result.is_empty() || !CGAL::is_closed(result))
            throw core::InputError("fabrication: the boolean of setup " + name +
                                   " failed (stock ∩ embedded shape is not a closed manifold); try another --fab-resolution");
        settleExact(result);
        pd.canonical = canonicalizeExact(result);
        // Only the outputs are rounded; `current` (exact) goes on to the next operation.
        currentSnap = snapshotOf(result);
        currentVolume = snapshotVolume(currentSnap);
        pd.targetSnap = currentSnap;
        rounding.run([&pd] { pd.target = roundExact(std::move(pd.targetSnap), pd.rot, pd.off); });
        out.shape = shapeSetup;
        // Volumes of the exact meshes (their points to double, stock frame): the stock of a
        // setup and the target of the one before have the same volume to the last bit.
        out.stockVolume = stockVolume;
        out.targetVolume = currentVolume;
        out.removedVolume = out.stockVolume - out.targetVolume;
        current = std::move(result);
    };
    // After the chain: the rounded meshes into the setups, the warnings in order.
    auto collectRounded = [&] {
        rounding.wait();
        auto warn = [&](const RoundedMesh& r, const std::string& name, const char* what) {
            if (r.badFaces + r.coincident + r.nonManifold + r.boundary > 0)
                fab.warnings.push_back("setup " + name + " " + what + ": after rounding to float, " +
                                       std::to_string(r.badFaces) + " degenerate or self-intersecting faces, " +
                                       std::to_string(r.coincident) + " coincident vertices, " +
                                       std::to_string(r.nonManifold + r.boundary) +
                                       " non-manifold or boundary elements are left (" +
                                       std::to_string(r.collapsedEdges) + " edges collapsed or flipped)");
        };
        for (std::size_t k = 0; k < pending.size(); ++k) {
            Pending& pd = pending[k];
            warn(pd.stock, pd.name, "stock");
            if (!pd.canonical)
                fab.warnings.push_back("setup " + pd.name + ": the target could not be put in canonical order (a vertex joins two sheets); its mesh may differ between runs");
            warn(pd.target, pd.name, "target");
            fab.setups[k].stock = std::move(pd.stock.mesh);
            fab.setups[k].target = std::move(pd.target.mesh);
        }
    };

    std::vector<std::uint32_t> laterFaces;
    // Per setup: its frame, the area of the charts still to mill that it reaches, the
    // boolean with its embedded shape, and the setup into the sequence.
    auto addSetup = [&](FabricationSetup fs, const SetupPlan& s, const HeightField& hf, double zLow, double zHigh) {
        fs.rotation = s.rot;
        fs.offset = s.off;
        laterFaces.clear();
        for (std::size_t f = 0; f < F; ++f)
            if (!done[static_cast<std::size_t>(plan.faceChart[f])]) laterFaces.push_back(static_cast<std::uint32_t>(f));
        fs.conflictArea = reachedArea(c, s, hf, laterFaces, &reachedMark);
        fab.wrongDirectionArea += fs.conflictArea;
        intersectStep(fs.name, shapeMesh(hf, zLow, zHigh), s.rot, s.off, fs);
        fab.setups.push_back(std::move(fs));
    };
    for (std::size_t i = 0; i < n; ++i) {
        const SetupPlan& s = sides[order[i]];
        for (int ci : s.chartIndex) done[static_cast<std::size_t>(ci)] = 1;
        // This setup's grid, staggered along the axis (gridStagger in the header).
        Grid gk = sg;
        HeightInput hk = sideInput(order[i], done);
        const double stagger = params.gridStagger * std::fmod(0.6180339887498949 * double(i + 1), 1.0);
        if (stagger > 0) {
            gk.x0 -= stagger * gk.cell;
            gk.nx += 1;
            hk.keep = sideKeep(c, sides[order[i]], gk, sideHigh);
        }
        const HeightField hf = embed(c.model, hk, gk, params);
        FabricationSetup fs;
        fs.kind = FabricationSetup::Kind::Side;
        fs.aDeg = s.aDeg;
        char buf[32];
        std::snprintf(buf, sizeof buf, "side-a%03d", static_cast<int>(std::lround(s.aDeg)) % 360);
        fs.name = buf;
        fs.charts = chartIds(s.chartIndex);
        addSetup(std::move(fs), s, hf, sideLow, sideHigh);
        progress.report(0.25 + 0.55 * double(i + 1) / double(n), "fabrication side");
    }

    if (params.endSetups) {
        const Grid eg = endGrid(c);
        const double xMid = 0.5 * (c.xMin + c.xMax);
        for (int e = 0; e < 2; ++e) {
            const bool topEnd = (e == 0) != params.bottomFirst;
            SetupPlan s;
            s.kind = e == 0 ? FabricationSetup::Kind::EndFirst : FabricationSetup::Kind::EndSecond;
            if (topEnd) {
                s.rot << 0, 1, 0, 0, 0, 1, 1, 0, 0;
                s.off = Vec3(0, 0, -c.L);
            } else {
                s.rot << 0, 1, 0, 0, 0, -1, -1, 0, 0;
                s.off = Vec3::Zero();
            }
            const auto kind = topEnd ? JobPlan::ChartInfo::Kind::Top : JobPlan::ChartInfo::Kind::Bottom;
            for (std::size_t ci = 0; ci < plan.charts.size(); ++ci)
                if (plan.charts[ci].kind == kind) {
                    s.chartIndex.push_back(static_cast<int>(ci));
                    done[ci] = 1;
                }
            HeightInput hi;
            hi.rot = s.rot;
            hi.off = s.off;
            hi.faceClass = classesFor(c, done);
            // The material around the end comes off down to the model's mid length, where
            // the other end's clearing meets it (seed A.3.5, scrap removal).
            hi.airFloor = (s.rot * Vec3(xMid, 0, 0) + s.off).z() - clearOverlap(params);
            hi.clearAir = true;
            hi.zLow = -c.L - 2.0;
            hi.zHigh = 2.0;
            const HeightField hf = embed(c.model, hi, eg, params);
            FabricationSetup fs;
            fs.kind = s.kind;
            fs.name = topEnd ? "end-top" : "end-bottom";
            fs.charts = chartIds(s.chartIndex);
            addSetup(std::move(fs), s, hf, hi.zLow, hi.zHigh);
            progress.report(0.8 + 0.1 * (e + 1), "fabrication ends");
            if (e == 1) {
                // The mold the part stands in while its second end is milled (seed A.3.5: "a
                // mold for the first one to secure and align the part"), as job.cpp mills it:
                // in the second end's X and Y, the part seen from below (the lowest model
                // point per node), lowered so that it sits moldDepth deep in a block whose top
                // is z = 0. The block reaches 6 mm beyond the stock all round and 8 mm below
                // the pocket. The exact negative of the model: the job's program mills it with
                // a seat clearance.
                const double firstSlab = params.bottomFirst ? c.xMin : c.L - c.xMax;
                fab.moldDepth = std::clamp(firstSlab + 2.0, 3.0, 15.0);
                Grid mg;
                mg.cell = params.resolution;
                mg.x0 = mg.y0 = -(c.R + 6.0);
                mg.nx = mg.ny = static_cast<int>(std::ceil((2 * c.R + 12.0) / mg.cell)) + 1;
                HeightInput below = hi;
                below.clearAir = false;
                below.keep.clear();
                const HeightField top = embed(c.model, below, mg, params);  // M: the model's top, second end up
                HeightField mold;
                mold.grid = mg;
                mold.M.assign(mg.size(), -kInf);  // no dilation: the pocket may only be larger
                mold.cls.assign(mg.size(), kAir);
                double zmin = kInf;
                for (const double m : top.M)
                    if (m > -kInf) zmin = std::min(zmin, -m);
                std::vector<double> floor(mg.size(), 0.0);
                for (std::size_t k = 0; k < mg.size(); ++k)
                    if (top.M[k] > -kInf) floor[k] = std::min(0.0, -top.M[k] - zmin - fab.moldDepth);
                // Between the nodes the part may dip a little lower than the mesh through
                // them: each node takes the lowest floor within one node around it.
                mold.H.assign(mg.size(), 0.0);
                for (int j = 0; j < mg.ny; ++j)
                    for (int i = 0; i < mg.nx; ++i) {
                        double v = floor[mg.at(i, j)];
                        for (int dj = -1; dj <= 1; ++dj)
                            for (int di = -1; di <= 1; ++di) {
                                const int a = i + di, b = j + dj;
                                if (a >= 0 && b >= 0 && a < mg.nx && b < mg.ny) v = std::min(v, floor[mg.at(a, b)]);
                            }
                        mold.H[mg.at(i, j)] = v;
                    }
                fab.mold = shapeMesh(mold, -(fab.moldDepth + 8.0), 0.0);
            }
        }
    }
    collectRounded();
    if (fab.wrongDirectionArea > 0)
        fab.warnings.push_back(fmt(fab.wrongDirectionArea) +
                               " mm^2 of the surface is reached before its own setup (milled from a non-planned direction)");
    progress.report(1.0, "fabrication done");
    return fab;
}

namespace detail {

namespace {
Grid testGrid(const std::vector<double>& values, int nx, int ny, double cell, double radius)
{
    if (nx < 0 || ny < 0 || values.size() != static_cast<std::size_t>(nx) * static_cast<std::size_t>(ny))
        throw core::UsageError("diskMinimum: the values do not fill the nx x ny grid");
    if (!(cell > 0) || !(radius >= 0)) throw core::UsageError("diskMinimum: cell must be > 0 and radius >= 0 mm");
    Grid g;
    g.cell = cell;
    g.nx = nx;
    g.ny = ny;
    return g;
}
} // namespace

std::vector<double> diskMinimum(const std::vector<double>& values, int nx, int ny, double cell, double radius)
{
    const Grid g = testGrid(values, nx, ny, cell, radius);
    return minFilter(g, values, disk(radius, cell), 0.0);
}

std::vector<double> diskMinimumDirect(const std::vector<double>& values, int nx, int ny, double cell, double radius)
{
    const Grid g = testGrid(values, nx, ny, cell, radius);
    return minFilterDirect(g, values, disk(radius, cell), 0.0);
}

} // namespace detail

FabricationFiles writeFabrication(const Fabrication& fabrication, const std::filesystem::path& dir)
{
    FabricationFiles files;
    files.frame = "setup frame, mm: the setup's chart faces look at +Z (the tool comes down along -Z), X along the "
                  "rotation axis from the stock's x = 0 end face, Y = Z = 0 on the axis (side setups: the stock frame "
                  "turned by A about +X); end setups: X = Y = 0 on the axis, Z = 0 on the stock's end face";
    for (std::size_t k = 0; k < fabrication.setups.size(); ++k) {
        const auto& s = fabrication.setups[k];
        char buf[32];
        std::snprintf(buf, sizeof buf, "%02zu-", k + 1);
        FabricationFileEntry e;
        e.name = s.name;
        e.directory = "setups/" + std::string(buf) + s.name;
        e.stock = e.directory + "/stock.stl";
        e.target = e.directory + "/target.stl";
        std::error_code ec;
        std::filesystem::create_directories(dir / e.directory, ec);
        if (ec) throw core::OutputError(dir / e.directory, "cannot create the folder: " + ec.message());
        core::writeMesh(s.stock, dir / e.stock);
        core::writeMesh(s.target, dir / e.target);
        files.setups.push_back(std::move(e));
    }
    if (fabrication.mold.faceCount() > 0) {
        core::writeMesh(fabrication.mold, dir / "mold.stl");
        files.mold = "mold.stl";
    }
    return files;
}

std::string fabricationSetupsJson(const Fabrication& fabrication, const FabricationFiles& files)
{
    using J = nlohmann::ordered_json;
    J arr = J::array();
    for (std::size_t k = 0; k < fabrication.setups.size(); ++k) {
        const auto& s = fabrication.setups[k];
        J j;
        j["name"] = s.name;
        j["kind"] = s.kind == FabricationSetup::Kind::Side ? "side" : s.kind == FabricationSetup::Kind::EndFirst ? "end-first" : "end-second";
        j["a_deg"] = s.kind == FabricationSetup::Kind::Side ? J(s.aDeg) : J();
        j["charts"] = s.charts;
        if (k < files.setups.size()) {
            j["stock"] = files.setups[k].stock;
            j["target"] = files.setups[k].target;
        }
        J rot = J::array();
        for (int r = 0; r < 3; ++r) rot.push_back(J::array({s.rotation(r, 0), s.rotation(r, 1), s.rotation(r, 2)}));
        j["stock_to_setup"] = {{"rotation", rot}, {"offset_mm", J::array({s.offset.x(), s.offset.y(), s.offset.z()})}};
        j["stock_volume_mm3"] = s.stockVolume;
        j["target_volume_mm3"] = s.targetVolume;
        j["removed_volume_mm3"] = s.removedVolume;
        j["conflict_area_mm2"] = s.conflictArea;
        arr.push_back(j);
    }
    return arr.dump(2);
}

} // namespace fresa::cam
