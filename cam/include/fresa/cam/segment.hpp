// Fresa — decomposition of the side region into height-field charts (seed appendix A.3.3,
// "Segmentation" and "Charts optimization"; eqs. A.4 and A.5).
//
// SPDX-License-Identifier: GPL-3.0-or-later
//
// Labels and conventions (fresa/cam/visibility.hpp, fresa/cam/axis.hpp):
//  - a face's direction is an index into Visibility::directions, the tool *travel*
//    direction d; the chart's elevation (the direction the chart looks at, its +Z in the
//    setup frame) is -d;
//  - AxisResult::topFaces (n . axis > 0) are fixed to Visibility::minusAxisIndex() (the
//    tool comes down along -axis onto the top), AxisResult::bottomFaces to
//    plusAxisIndex(); every other face is a *side* face and takes one of the
//    Visibility::sideCount() side directions (the graph-cut labels).
//
// Energy (seed A.3.3): E(l) = sum_f D(f, l_f) + sum_(p,q) S(p, q, l) over the edges, with
//   D(f, l) = (1 - n_f . elevation(l)) = (1 + n_f . d_l)   if f is visible along d_l (eq. A.4)
//             infinity                                   otherwise,
//   S(p, q) = c + d (C(p) + C(q)) / 2   if l_p != l_q, 0 otherwise (eq. A.5),
// C the face saliency in [0, 1]. The seed sums D per face and S per edge, which only
// means the same thing on a uniform tessellation. Fresa weights D(f) by a_f / mean face
// area and S(p, q) by |e| / mean edge length, so the energy measures surface area and
// boundary length (it does not change when a face is split), and on the uniform meshes
// the seed works on (A.3.1 remeshes them) the weights are ~1 and c = 30, d = 25 keep the
// seed's meaning.
//
// A side face that no side direction sees (a pocket, a degenerate face) can take any side
// label at its alignment cost 1 + n_f . d (eq. A.4 without the infinity): it is non-visible
// whatever it gets, so it simply joins its neighbours' chart instead of forming a chart of
// its own. It is reported in nonVisibleFaces.
//
// Optimisation: alpha-expansion [BVZ01] with Boykov-Kolmogorov max-flow (CGAL's MaxFlow
// implementation). Each expansion's graph holds only the faces that can take alpha (visible
// along it) and do not have it yet; every other face is fixed, so a graph holds about
// the faces of a half-turn of directions instead of the whole mesh. The start is the
// best visible label of each face (minimum D); a label is expanded again only when some
// face it could take, or a neighbour of one, changed since its last expansion (an
// expansion over unchanged labels is a no-op). Sweeps over the labels until a sweep
// lowers no energy or maxSweeps. A label and its opposite direction (which can take no
// common face) are expanded on two threads; the second move is recomputed whenever the
// first changed a face it depends on, so the result is the serial one, bit for bit,
// whatever the thread count.
//
// Charts: the connected components (across shared edges) of equal direction. Side charts
// smaller than minChartAreaRatio x the total surface area are merged, smallest first
// (ties: lowest first face): its faces are re-assigned from its border inwards, ring by
// ring, each taking the label of an already assigned neighbour (outside the chart, or
// re-assigned in an earlier ring) with the lowest D — a visible one when there is one,
// else the best aligned, and that face becomes non-visible (seed: "this strategy can
// assign some face to a direction from which it is non-visible"). Top and bottom charts
// are never merged away and never absorb side faces; a small side chart touching no other
// side chart stays.
//
// Boundary smoothing with face splitting (Fig. A.8) runs after this step: boundary_smoothing.hpp.
#pragma once

#include "fresa/cam/axis.hpp"
#include "fresa/cam/visibility.hpp"
#include "fresa/core/mesh.hpp"
#include "fresa/core/params.hpp"
#include "fresa/core/progress.hpp"

#include <cstdint>
#include <span>
#include <vector>

namespace fresa::cam {

struct SegmentParams {
    /// c of eq. A.5, per unit (mean) edge length: cost of a chart boundary. Seed: 30.
    /// Range [0, 1e6].
    double compactness = 30.0;
    /// d of eq. A.5: extra boundary cost on salient faces (saliency in [0, 1]). Seed: 25.
    /// Range [0, 1e6].
    double saliencyFactor = 25.0;
    /// Side charts with area below this fraction of the total surface area are merged
    /// into their neighbours. The seed's code uses 1 % (../shared/data/README.md); its
    /// text says 0.01 %. 0 disables merging. Range [0, 1].
    double minChartAreaRatio = 0.01;
    /// Maximum alpha-expansion sweeps over all labels. Range [1, 1000].
    int maxSweeps = 8;
    /// Coarse-to-fine search: full expansions of every 4th label first, then each label
    /// only over the faces holding a nearby label (+-4) or within 4 rings of its chart.
    /// Measured on the shared models: 3-7x faster, same chart counts but for one extra
    /// chart on moai and BU, energy -2.7 % to +5.4 % of the full search (up to +21 % on a
    /// symmetric synthetic cylinder). Off by default:
    /// the full search is the seed's optimisation; a user iterating on parameters wants
    /// this on.
    bool coarseToFine = false;
};

/// Flag names: compactness, saliency-factor, min-chart-area (fraction, ""), max-sweeps,
/// coarse-to-fine.
const core::ParamTable<SegmentParams>& segmentParamTable();

struct Chart {
    int id = 0;        ///< index into Segmentation::charts
    int direction = 0; ///< index into Visibility::directions
    /// A angle of the side direction, degrees in [0, 360) (Visibility::angles); NaN for
    /// the top and bottom charts.
    double angleDeg = 0.0;
    double area = 0.0;                ///< mm^2
    std::vector<std::uint32_t> faces; ///< ascending face indices, connected across edges
};

struct Segmentation {
    std::vector<int> faceDirection; ///< #F, index into Visibility::directions
    std::vector<int> faceChart;     ///< #F, index into charts
    /// Top charts, then bottom charts, then side charts by angle, then by decreasing area,
    /// then by first face (deterministic).
    std::vector<Chart> charts;
    double nonVisibleArea = 0.0; ///< mm^2, total area of nonVisibleFaces
    /// Ascending faces not visible along their final direction (after merging), among
    /// them the side faces that no side direction sees.
    std::vector<std::uint32_t> nonVisibleFaces;
    /// Energy (eqs. A.4, A.5, weighted as above) of the graph-cut labelling, before the
    /// chart merge (which may make it infinite); see segmentationEnergy().
    double energy = 0.0;
    int sweeps = 0;     ///< alpha-expansion sweeps run
    int expansions = 0; ///< max-flow problems solved
};

/// Segments the side region of `mesh` into charts (seed A.3.3).
/// Inputs: `vis` from computeVisibility() on `mesh` about axis.axis (the same unit axis
/// within 1e-6), `axis` from findBestAxis() on `mesh`, `faceSaliency` #F values in [0, 1]
/// (SaliencyResult::face or readFaceSaliency). Deterministic.
/// Throws core::InputError when the sizes disagree, the axes differ, a saliency value is
/// outside [0, 1], a top/bottom face index is out of range or in both lists, or the mesh
/// is invalid; core::UsageError for a parameter outside its range; core::Cancelled on
/// cancel. Progress: "segmentation" per expansion, then "chart merge".
Segmentation segment(const core::Mesh& mesh, const Visibility& vis, const AxisResult& axis,
                     std::span<const double> faceSaliency, const SegmentParams& params, core::Progress& progress);

/// The energy segment() minimises, for any labelling `faceDirection` (#F directions):
/// the weighted data term over the side faces plus the weighted smoothness over all
/// edges (edges touching the top/bottom faces add a constant). +infinity when a side face
/// has a non-side direction, or a direction along which it is not visible while some
/// side direction sees it. Top/bottom faces must carry their fixed directions
/// (InputError otherwise). Same preconditions and errors as segment().
double segmentationEnergy(const core::Mesh& mesh, const Visibility& vis, const AxisResult& axis,
                          std::span<const double> faceSaliency, const SegmentParams& params,
                          std::span<const int> faceDirection);

} // namespace fresa::cam
