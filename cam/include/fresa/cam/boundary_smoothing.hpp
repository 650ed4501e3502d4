// Fresa — chart boundary smoothing with mesh refinement (seed appendix A.3.3, last paragraph of "Charts optimization", Fig. A.8).
// SPDX-License-Identifier: GPL-3.0-or-later
//
// Seed (A.3.3): "Even if the graph-cut usually produces acceptable results, the boundaries
// might depend on the initial tessellation. Therefore, we perform a Laplacian smoothing of
// the boundary lines, re-projecting the coordinates in the shape's tangent space and
// refining the original triangle mesh."
//
// How Fresa does it (the seed gives no details):
//  1. Each vertex gets a chart-membership vector m(v): the share of its corner angles lying
//     in each chart (sparse; one entry away from the boundaries). Uniform-Laplacian (Jacobi)
//     iterations diffuse it, m <- (m + mean of the neighbours' m) / 2, `iterations` times.
//  2. The new boundary is the max-membership interface of the piecewise-linear m: a vertex
//     takes the chart of largest membership (preferring one that every incident face may
//     take); an edge whose ends take different charts A, B is cut where m_A - m_B, linear
//     along the edge, is zero; a triangle is split along the segments joining its cut
//     points (three charts: around the mean of its three cut points).
//  Diffusing an indicator and thresholding it is the threshold-dynamics (MBO) form of
//  curvature flow, i.e. of Laplacian smoothing of the boundary polylines: zig-zags that
//  follow the tessellation are damped, straight or gently curved boundaries stay put
//  (only a loop's curvature makes it creep inward, ~iterations/(2 R) edge lengths for a
//  loop of radius R edges). Triple points and closed loops need no special case, and the
//  new boundary lies on the surface by construction: the cut points are on the mesh's edges
//  and faces, so the seed's "re-projection in the tangent space" is exact here.
//  3. Refinement: new vertices lie on existing edges (one cut point per edge at most, shared
//     by both faces, so the result stays conforming, closed and manifold when the input is)
//     or inside a face (the 3-chart centre). Every new face lies in its parent face's plane
//     with its orientation: surface area, enclosed volume and normals are unchanged up to
//     rounding. A cut point nearer than minSplit x the edge length to an end snaps to that
//     vertex (the pieces it would cut off are empty and dropped), so no piece is a sliver,
//     and a boundary already running along edges (its vertices' memberships tie) stays put.
//  4. Validity: a piece may only take a chart `allowed` for its parent face (the plan's rule:
//     its original chart, or a side chart whose direction sees the face, seed eq. A.4 —
//     the data term is infinite otherwise; top/bottom boundaries are kept). A face where the
//     split would break the rule, or a chart that would lose all its faces or fall into
//     several pieces, keeps its original boundary: such faces stay whole with their original
//     chart (repeated until no chart breaks; they still get the cut points of their
//     neighbours on their edges, fanned from one of those cut points).
//  5. The boundaries never get longer: when the refined boundary is longer in total than the
//     original one (boundaries that already ran straight along edges), the identity
//     refinement is returned (keptFaces = #F).
//
// The result is a MeshRefinement: for each new face its parent face, for each new vertex up
// to three source vertices and weights (barycentric in the parent face). The same refinement
// applies to any mesh with the same faces (the plan's unfiltered model and filtered model).
// Deterministic (serial; same input, same bits).
#pragma once

#include "fresa/cam/segment.hpp"
#include "fresa/cam/visibility.hpp"
#include "fresa/core/mesh.hpp"
#include "fresa/core/params.hpp"
#include "fresa/core/progress.hpp"

#include <array>
#include <cstdint>
#include <functional>
#include <span>
#include <vector>

namespace fresa::cam {

struct BoundarySmoothingParams {
    bool enabled = true;    ///< off: the plan keeps the graph-cut boundaries on the original faces
    /// Jacobi iterations of the membership diffusion (step 1). 0 still moves the boundary off
    /// the mesh edges onto the cut points of the undiffused membership. Range [0, 200].
    int iterations = 12;
    /// Snap distance of a cut point to an edge's ends, as a fraction of the edge length
    /// (step 3): cuts lie at exactly an end or in [minSplit, 1 - minSplit], so no new face
    /// is a sliver. Range [0.01, 0.45].
    double minSplit = 0.1;
};

/// Flags: boundary-smoothing, boundary-smoothing-iterations, boundary-min-split.
const core::ParamTable<BoundarySmoothingParams>& boundarySmoothingParamTable();

/// A refinement of a triangle mesh: new faces inside the old ones, new vertices on the old
/// edges or faces.
struct MeshRefinement {
    std::size_t sourceVertices = 0, sourceFaces = 0;  ///< sizes of the refined mesh
    /// Per refined vertex: up to three source vertices and weights summing to 1 (unused
    /// slots have weight 0). The first sourceVertices vertices are the source's own ({i}, {1}).
    std::vector<std::array<core::Index, 3>> vertexSources;
    std::vector<std::array<double, 3>> vertexWeights;
    std::vector<std::array<core::Index, 3>> faces;  ///< refined triangles, counter-clockwise like their parents
    std::vector<std::uint32_t> faceParent;          ///< per refined face, its source face (non-decreasing)

    std::size_t vertexCount() const { return vertexSources.size(); }
    std::size_t faceCount() const { return faces.size(); }
    /// The identity refinement of a mesh with `vertices` vertices and these triangles.
    static MeshRefinement identity(const core::Mesh& triangles);
};

/// `mesh` refined: vertices interpolated with the weights, the refined triangles, face
/// attributes copied from the parent, vertex scalars interpolated, vertex labels/colours from
/// the heaviest source. Throws core::InputError when `mesh` does not have the source's
/// vertex and face counts.
core::Mesh refineMesh(const MeshRefinement& r, const core::Mesh& mesh);

/// Per-face values carried through the refinement (each new face takes its parent's value).
template <class T>
std::vector<T> refineFaceValues(const MeshRefinement& r, std::span<const T> values)
{
    std::vector<T> out;
    out.reserve(r.faceCount());
    for (const std::uint32_t p : r.faceParent) out.push_back(values[p]);
    return out;
}
/// Per-vertex scalars interpolated with the vertex weights.
std::vector<double> refineVertexValues(const MeshRefinement& r, std::span<const double> values);
/// An ascending list of source faces -> the ascending list of their refined faces.
std::vector<std::uint32_t> refineFaceList(const MeshRefinement& r, std::span<const std::uint32_t> sourceFaces);

struct BoundarySmoothingResult {
    MeshRefinement refinement;
    std::vector<int> faceChart;      ///< per refined face, its chart
    double lengthBefore = 0;         ///< mm, total chart boundary length of the input labelling
    double lengthAfter = 0;          ///< mm, the same on the refined mesh
    std::size_t keptFaces = 0;       ///< source faces kept whole with their original chart (steps 4, 5)
    int rounds = 0;                  ///< step-4 rounds until no chart broke
};

/// May face `face` (of the source mesh) take chart `chart`? Must be true for its own chart.
using ChartRule = std::function<bool(std::size_t face, int chart)>;

/// Smooths the boundaries between the charts `faceChart` (#F, values >= 0) of `triangles`
/// (a valid triangle mesh, mm), as described above. `allowed` restricts which chart a piece
/// of a face may take (empty: any chart). With params.enabled false returns the identity
/// refinement. Progress: "boundary smoothing" per stage; cancellable.
/// Throws core::InputError for a non-triangle mesh or mismatched sizes / negative labels,
/// core::UsageError for a parameter outside its range.
BoundarySmoothingResult smoothBoundaries(const core::Mesh& triangles, std::span<const int> faceChart,
                                         const ChartRule& allowed, const BoundarySmoothingParams& params,
                                         core::Progress& progress);

/// The plan's rule: a face keeps its own chart, or takes a *side* chart whose direction sees
/// it (vis.visible); faces of top/bottom charts and top/bottom charts are never exchanged.
/// `seg` and `vis` must describe the same mesh (kept by reference: they must outlive it).
ChartRule visibleChartRule(const Segmentation& seg, const Visibility& vis);

/// Total length (mm) of the edges whose two faces are in different charts (each edge once;
/// an edge of more than two faces counts when its faces are not all in one chart).
double chartBoundaryLength(const core::Mesh& triangles, std::span<const int> faceChart);

} // namespace fresa::cam
