// Fresa — detail recovery after the prefilter (seed A.3.4, eq. A.6): restore the original differential coordinates under per-face height-field constraints.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// The plan segments the Taubin-filtered model (seed A.3.1), which has lost the model's high
// frequencies. Seed A.3.4 puts them back chart by chart with a Laplacian surface
// reconstruction constrained to stay millable:
//
//     argmin_v || delta(v) - delta(w) ||^2   s.t.  n_f . l(f) >= 0  for every face f incident in v   (A.6)
//
// where w is v's vertex in the unfiltered mesh, delta the differential coordinates, n_f the
// face normal in the deforming mesh and l(f) the elevation direction of f's chart (the
// height-field direction of eq. A.4's label: minus the milling direction). As the seed says,
// the energy is minimised by coordinate descent: one vertex at a time, the others frozen.
//
// Choices the seed leaves open (and why):
// - delta is the uniform ("umbrella") Laplacian, v minus the mean of its neighbours: the
//   Taubin filter of A.3.1 uses the same operator, so restoring it undoes exactly what the
//   filter removed where no constraint binds.
// - With its neighbours frozen, each vertex's sub-problem is a 3-D quadratic programme with
//   one half-space per incident face (n_f . l is linear in v). It is solved exactly by
//   enumerating the active sets of one, two and three constraints (KKT: feasible, non-
//   negative multipliers), so a vertex moves as far as the constraints let it, not only
//   along a line.
// - A face whose constraint is already violated when the descent starts (a face the
//   segmentation assigned to a direction that does not see it, e.g. after a small-chart
//   merge) cannot be repaired by this energy; its constraint becomes "do not get worse"
//   (n_f . l may not decrease below its current value), and it is reported.
// - Sweeps run in vertex order (Gauss-Seidel), serially: the result is the same bits on
//   every machine. They stop after `iterations` sweeps or when no vertex moved more than
//   `tolerance`.
//
// Units: mm. Deterministic.
#pragma once

#include "fresa/core/mesh.hpp"
#include "fresa/core/params.hpp"
#include "fresa/core/progress.hpp"

#include <cstdint>
#include <vector>

namespace fresa::cam {

struct DetailRecoveryParams {
    bool enabled = true;       ///< off: the plan keeps the filtered shape for its figures
    int iterations = 100;      ///< coordinate-descent sweeps at most
    double tolerance = 1e-5;   ///< mm: stop when no vertex moved more than this in a sweep
};

/// Flags: detail-recovery, recovery-iterations, recovery-tolerance.
const core::ParamTable<DetailRecoveryParams>& detailRecoveryParamTable();

struct DetailRecoveryResult {
    core::Mesh restored;                        ///< the filtered mesh's faces, vertices moved (mm)
    /// Faces with n_f . l(f) < 0 in the restored mesh, ascending: not millable from their
    /// chart's direction (seed Fig. A.9's black faces).
    std::vector<std::uint32_t> nonVisibleFaces;
    double nonVisibleArea = 0;                  ///< mm^2
    /// Fidelity (issue #3): distance from each restored vertex to its original vertex,
    /// relative to the original's bounding-box diagonal (seed: < 1e-2 on average).
    double meanDistance = 0, maxDistance = 0;
    /// The same for the filtered mesh, before the recovery (what the recovery improved on).
    double filteredMeanDistance = 0, filteredMaxDistance = 0;
    int sweeps = 0;                             ///< sweeps run
};

/// Restores `original`'s differential coordinates on `filtered` (the same vertex count and
/// the same faces, triangles: cam::PrepareResult's model and filtered) under eq. A.6, with
/// `faceElevation[f]` the unit elevation direction l(f) of face f's chart (#F). Progress
/// stage "detail recovery" once per sweep; cancellable. Throws core::InputError when the
/// meshes or the directions do not match, core::UsageError for parameters out of range.
DetailRecoveryResult recoverDetail(const core::Mesh& original, const core::Mesh& filtered,
                                   const std::vector<core::Vec3>& faceElevation, const DetailRecoveryParams& params,
                                   core::Progress& progress);

} // namespace fresa::cam
