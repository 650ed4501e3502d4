// Fresa — SkinMixer's boundary stitching of the blend surface to the preserved faces (seed 4.2.4).
//
// SPDX-License-Identifier: GPL-3.0-or-later
//
// After the field blending (blend_field.hpp) an operation has the preserved faces of its
// inputs (FaceClass::Preserved) and the blend region `surface` of the isosurface, whose
// borders lie next to the preserved borders but do not share their vertices. stitchBoundaries
// edits the surface along its borders so that it ends exactly on the preserved border
// vertices (seed 4.2.4, Fig. 4.19), then joins both into one mesh:
//  1. The surface is triangulated (a quad by its shorter diagonal) and its borders are
//     regularised by a morphological opening of its face set ([CKS00]) in which the outside
//     counts as a missing face, so `regularisationIterations` rings of border faces are
//     eroded and dilated back (removes islands and protrusions made only of faces with a
//     border edge, i.e. narrower than 2 x iterations + 1 faces); faces around a vertex
//     where several fans meet are then removed (all fans but the largest) so every vertex is
//     manifold.
//  2. Border loops/chains (borderChains): E_p, the borders of the preserved faces that were
//     not borders of the input mesh ("we do not consider the border chains which were
//     already boundaries of the original models"), and E_q, the border loops of the surface.
//  3. Pairing: repeatedly the pair (e_p, e_q) with the least average closest-point distance
//     (symmetric: the mean of both directions' mean vertex-to-polyline distance) until E_p or
//     E_q is used up. A pair is a candidate only when e_q, walked in its faces' direction,
//     runs against e_p: the mean over e_p's edges of the cosine between the edge and the
//     e_q edge closest to its midpoint is <= -1/2. Both meshes then face the same way
//     across the seam and the joined mesh stays consistently oriented; a loop of a doubled
//     sheet of the isosurface, which runs along e_p and back, is refused. Candidates
//     farther than pairDistanceLimit are refused too. Surface components none of whose
//     loops is paired are discarded.
//  4. Parameterisation (eq. 4.8) of each pair: both chains get `chainSmoothingIterations`
//     3D Laplacian steps (weight 1/2, ends of open chains fixed) and are parameterised by arc
//     length in that smoothed space, l_p from s_p = delta(s_q) and l_q from s_q, s_q the
//     vertex of e_q closest to e_p (for an open e_p: closest to its first vertex, l_p from
//     that vertex, and only e_q's stretch up to its vertex closest to e_p's last vertex is
//     parameterised; the rest is the gap between e_p's ends and keeps its border).
//     t minimises alpha D + (1 - alpha) R under t(v_i) < t(v_{i+1})
//     (solveStitchParameterisation, exact). Two choices the seed leaves open: l_q is scaled
//     to e_p's length when both are closed (else R pulls t out of e_p's parameter range;
//     equal lengths give the seed's energy), and l_p(delta(v)) of a closed e_p is taken
//     modulo its length, the representative nearest the scaled l_q(v) (the wrap at s_p).
//     e_q is walked against its faces' direction, the orientation that matches e_p (step 3
//     refused the loops that do not run against e_p), so the seam is consistently oriented.
//  5. Edge splits: every vertex of e_p splits the e_q edge whose t interval holds its l_p;
//     the new vertex gets the e_p vertex's coordinates exactly.
//  6. Edge collapses: each old border vertex of e_q between two split vertices is collapsed
//     along the border onto the split vertex nearer along the border (the first half of a
//     run, by border arc length, onto the run's first one), when the link condition holds
//     (common neighbours of the edge's ends = apexes of its face: the surface stays a
//     2-manifold). Otherwise the hole filling fallback closes it with the ear triangle of
//     its two border neighbours; when an inner edge already joins those two it is split at
//     its midpoint first (then the collapse is retried). Otherwise the vertex counts as
//     unresolved and stays a border vertex.
//  7. Smoothing, border vertices fixed: `adaptiveIterations` Laplacian steps weighted by
//     w = clamp((s - adaptiveThreshold) / (1 - adaptiveThreshold), 0, 1), s the largest
//     select value of the vertex's field origins (BlendSurface::origins; if absent,
//     w = max(0, 1 - (d - 1) / adaptiveRings), d the edge distance to a border), then
//     `smoothingIterations` steps of weight `smoothingWeight` (seed: 5 steps, threshold 0.9;
//     5 steps, weight 0.7).
//     Both are Jacobi steps p <- p + w (mean of neighbours - p).
// The result is one mesh: the preserved faces of input 0 then input 1 (their vertices in
// ascending original index, positions and corner order exactly as in the input), then the
// stitched surface triangles, sharing the preserved border vertices by index.
//
// Units: lengths in the meshes' unit (mm for fabrication). Deterministic: serial, every tie
// broken by index.
#pragma once

#include "fresa/composer/blend_field.hpp"
#include "fresa/composer/selection.hpp"
#include "fresa/core/mesh.hpp"
#include "fresa/core/params.hpp"
#include "fresa/core/progress.hpp"

#include <cstdint>
#include <span>
#include <vector>

namespace fresa::composer {

struct StitchParams {
    double alpha = 0.9;                ///< alpha of eq. 4.8 (seed: 0.9), in [0, 1]
    int regularisationIterations = 1;  ///< erosions then dilations of the border opening (step 1)
    int chainSmoothingIterations = 10; ///< 3D Laplacian steps on the chains before the arc lengths (seed gives none)
    /// Strict monotonicity of eq. 4.8 as t(v_{i+1}) - t(v_i) >= minGap x (l_p length / #e_q).
    double minGapFraction = 1e-3;
    /// Refuse pairs whose average closest-point distance exceeds this many mean edge lengths
    /// of e_p (not in the seed, which pairs whatever is left; 0: no limit).
    double pairDistanceLimit = 4.0;
    int adaptiveIterations = 5;     ///< first smoothing (seed: 5)
    double adaptiveThreshold = 0.9; ///< select value below which it has no effect (seed: 0.9), in [0, 1)
    int adaptiveRings = 3;          ///< fallback weight's reach in edge rings when there are no origins
    int smoothingIterations = 5;    ///< second smoothing (seed: 5)
    double smoothingWeight = 0.7;   ///< its weight (seed: 0.7), in [0, 1]
};

/// Flags --stitch-alpha, --stitch-regularisation, --stitch-chain-smoothing, --stitch-min-gap,
/// --stitch-pair-distance, --stitch-adaptive-iterations, --stitch-adaptive-threshold, --stitch-adaptive-rings,
/// --stitch-smoothing-iterations, --stitch-smoothing-weight.
const core::ParamTable<StitchParams>& stitchParamTable();

/// An ordered border chain: consecutive vertices are joined by a border edge, in the
/// direction of the face that owns the edge; `closed` adds the edge back from the last to
/// the first.
struct BorderChain {
    std::vector<core::Index> vertices;
    bool closed = false;
};

/// Border chains of the faces f of `mesh` with faceMask[f] != 0 (all faces if faceMask is
/// empty): edges used by exactly one of those faces (edges used by more are not borders).
/// Open chains first (from
/// vertices with more outgoing than incoming border edges, ascending), then loops, each
/// started at its lowest unused edge; at a vertex with several outgoing edges the lowest
/// target is taken. Throws core::InputError when faceMask has the wrong size.
std::vector<BorderChain> borderChains(const core::Mesh& mesh, std::span<const std::uint8_t> faceMask = {});

/// E_p of one input (step 2): the border chains of its preserved faces made of edges that
/// are inner edges of the whole mesh (used by two or more faces). Throws core::InputError
/// when faceClass has the wrong size.
std::vector<BorderChain> cutBorderChains(const core::Mesh& mesh, std::span<const FaceClass> faceClass);

/// Weighted isotonic regression by pool-adjacent-violators: the non-decreasing x minimising
/// sum w_i (x_i - y_i)^2 (w empty: all 1; else same size, every w_i > 0). Exact, O(n).
std::vector<double> isotonicRegression(std::span<const double> y, std::span<const double> w = {});

/// Eq. 4.8 exactly: argmin alpha sum (t_i - d_i)^2 + (1 - alpha) sum (t_i - r_i)^2 subject to
/// t_{i+1} - t_i >= minGap (>= 0; the seed's strict "<" for minGap > 0). The energy is
/// sum (t_i - c_i)^2 + const with c_i = alpha d_i + (1 - alpha) r_i; substituting
/// t_i = u_i + i minGap turns the gap constraints into u non-decreasing, an isotonic
/// regression of c_i - i minGap. d and r have the same size. Throws core::UsageError for
/// alpha outside [0, 1] or minGap < 0.
std::vector<double> solveStitchParameterisation(std::span<const double> d, std::span<const double> r, double alpha,
                                                double minGap);

struct StitchStatistics {
    std::size_t preservedChains = 0;  ///< |E_p| over the inputs
    std::size_t surfaceLoops = 0;     ///< |E_q| after the regularisation
    std::size_t pairs = 0;            ///< loops paired and stitched
    std::size_t regularisedFaces = 0; ///< surface triangles removed by step 1
    std::size_t discardedFaces = 0;   ///< triangles of unpaired surface components
    std::size_t splits = 0;           ///< edge splits (= vertices of the paired e_p)
    std::size_t collapses = 0;
    std::size_t holeFillTriangles = 0;
    std::size_t blockingSplits = 0;    ///< inner edges split because they joined a vertex's border neighbours
    std::size_t incompatiblePairs = 0; ///< (e_p, e_q) candidates refused for their orientation
    std::size_t distantPairs = 0;      ///< candidates refused by pairDistanceLimit
    std::size_t unresolved = 0;        ///< old border vertices neither collapsed nor filled
    double worstPairDistance = 0.0;    ///< largest average closest-point distance of a pair (mesh units)
};

struct StitchedMesh {
    core::Mesh mesh;                         ///< preserved faces then stitched triangles
    std::vector<std::int8_t> vertexInput;    ///< per vertex: input of a preserved vertex, -1 for a new one
    std::vector<std::int32_t> sourceVertex;  ///< per vertex: its index in that input's mesh, -1 for a new one
    std::vector<std::int32_t> surfaceVertex; ///< per vertex: its BlendSurface::surface index for a new one, else -1
    std::vector<std::int8_t> faceInput;      ///< per face: input of a preserved face, -1 for a stitched one
    std::vector<std::int32_t> sourceFace;    ///< per face: its index in that input's mesh, -1 for a stitched one
    std::size_t preservedFaces = 0;          ///< faces [0, preservedFaces) are the preserved ones
    StitchStatistics statistics;
};

/// Steps 1–7 for one operation. `inputs` are the operation's inputs (BlendField::inputs()),
/// `blend` its extracted surface. Throws core::UsageError for parameters outside
/// stitchParamTable(); core::InputError when an input's faceClass size differs from its
/// mesh, the blend surface is invalid or has an edge used by more than two faces. Reports
/// "regularising", "pairing", "stitching", "smoothing"; a cancel throws core::Cancelled.
StitchedMesh stitchBoundaries(std::span<const BlendInput> inputs, const BlendSurface& blend, const StitchParams& params,
                              core::Progress& progress);

} // namespace fresa::composer
