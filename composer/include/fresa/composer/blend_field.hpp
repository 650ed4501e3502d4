// Fresa — SkinMixer's surface fields: signed fields of the non-preserved faces, select-value fields, blending, isosurface (seed 4.2.3).
//
// SPDX-License-Identifier: GPL-3.0-or-later
//
// For one operation (seed 4.2.7: each operation has its own fields) with one input (Remove,
// Detach) or two (Replace: the receiver and the donor, the donor already moved into the
// receiver's frame, skeleton_merge.hpp), BlendField computes, following seed 4.2.3:
//  1. Field faces per input (fieldFaces): for Replace the blended faces (mean select value
//     in (0, 1)); for Remove / Detach the faces not discarded with a vertex whose select
//     value is in (0.5, 1) ("closing by signing the field"). Both plus a ring of preserved
//     faces: those with a vertex within `ringVoxels` voxels (15, the seed's radius) of a
//     border vertex of the preserved set, measured along the preserved faces' edges
//     (Dijkstra), "for robustness ... in case of a tiny surface".
//  2. The unsigned distance of those faces (openvdb::tools::meshToVolume with
//     UNSIGNED_DISTANCE_FIELD) with its closest-polygon index grid, in a band of
//     `bandVoxels` voxels.
//  3. The sign from the fast generalised winding number of the same faces (winding_number.hpp):
//     negative where w > 1/2. The band must reach every point inside the part, or the
//     inactive inside would read as outside; the automatic band (bandVoxels = 0) is half the
//     middle extent of the field faces' bounding box plus 2 voxels (the radius of a tube
//     whatever its length), which covers limbs and torsos cut across.
//  4. "Re-extract and re-sign": the zero isosurface of that discontinuous field (it closes
//     the open borders where w crosses 1/2) is meshed (volumeToMesh) and turned back into a
//     proper signed distance F_i (meshToLevelSet), same band.
//  5. Select-value fields S_i: at each voxel centre X, the select values interpolated at the
//     closest point of X's closest polygon (from the index grid) by the barycentre split of
//     Fig. 4.15c (polygonWeights); 0 where the index grid has no polygon.
//  6. The blended field F: Replace by eqs. 4.4–4.7 with the threshold t (0.99):
//       S1 >= t, S2 < t: F1;   S1 < t, S2 >= t: F2;   S1, S2 <= 1 - t: (F1 + F2) / 2;
//       S1, S2 >= t: (S1 F1 / d1^2 + S2 F2 / d2^2) / (S1 / d1^2 + S2 / d2^2);
//       otherwise (S1 F1 + S2 F2) / (S1 + S2);
//     d_i the distance to input i's closest field face. The both->= t case is not the
//     seed's (which uses eq. 4.4 there, the plain average): the preserved regions overlap in
//     space when a donor's cut lies beside the receiver's preserved ring (whose S = 1
//     reaches the whole band), and the average's zero set misses the donor's border by
//     several voxels (BCN_Epileptic's upper arm replaced by Testwuson's leg, issue #8); the
//     Shepard weights give F = F_i on input i's own faces, so the isosurface runs through
//     both preserved borders, as eqs. 4.5/4.6 intend for S close to 1.
//     In union mode (seed 4.4.2), min(F1, F2). Remove / Detach: F = F1.
//  7. The isosurface of F (volumeToMesh, adaptivity 0 by default) = `closed`; then
//     "refining the isosurface": a vertex whose origin polygon (the closest of both inputs'
//     closest polygons) is a preserved face is deleted with its faces (Remove / Detach:
//     always, the seed's rule; Replace: only when it lies within 1 voxel of that face: between
//     close inputs the blend passes beside a preserved face of the other input and deleting
//     it punched holes in the new surface or cut it along its length, one border loop along
//     both cuts). Components left with no vertex whose origin is a non-preserved face (the
//     closures beyond the ring) are dropped too. This leaves the blend region `surface`,
//     whose borders lie next to the preserved borders.
//
// Units: lengths in the meshes' unit (mm for fabrication); voxel size in the same unit.
// Default voxel size (seed 4.2.7): 0.7 x the smallest average edge length of the inputs.
// Memory: a guard refuses (core::InputError, before any allocation) when the estimated peak
// exceeds memoryLimitGiB, and says which voxel size would fit.
// Determinism: every voxel is computed independently and written once; OpenVDB's conversions
// are deterministic for a given input (the tests check bytes of two runs).
// OpenVDB stays inside blend_field.cpp (pimpl), like distance_field.cpp.
#pragma once

#include "fresa/composer/selection.hpp"
#include "fresa/composer/winding_number.hpp"
#include "fresa/core/mesh.hpp"
#include "fresa/core/params.hpp"
#include "fresa/core/progress.hpp"

#include <array>
#include <cstdint>
#include <memory>
#include <span>
#include <vector>

namespace fresa::composer {

struct BlendFieldParams {
    /// Voxel edge (mesh units, mm). 0: voxelFactor x the smallest average edge length of the
    /// inputs (seed 4.2.7).
    double voxelSize = 0.0;
    double voxelFactor = 0.7;  ///< seed 4.2.7; used when voxelSize is 0
    /// Radius of the ring of preserved faces added to the field faces, in voxels (seed 4.2.3: 15).
    double ringVoxels = 15.0;
    /// Band half width of every grid, in voxels; 0: automatic (see the file comment).
    double bandVoxels = 0.0;
    /// t of eqs. 4.5–4.7 (seed: 0.99), in (0.5, 1].
    double threshold = 0.99;
    /// volumeToMesh adaptivity in [0, 1]; 0 keeps every voxel's polygon.
    double adaptivity = 0.0;
    /// Refuse fields whose estimated peak memory exceeds this (GiB = 2^30 bytes).
    double memoryLimitGiB = 4.0;
    /// Replace only: F = min(F1, F2) instead of eqs. 4.4–4.7 (seed 4.4.2, for figurines).
    bool unionMode = false;
    WindingNumberParams winding;  ///< for the sign (not in the ParamTable: winding_number.hpp has its own)
};

/// Flags --voxel-size, --voxel-factor, --ring-voxels, --band-voxels, --blend-threshold,
/// --adaptivity, --field-memory-limit, --union.
const core::ParamTable<BlendFieldParams>& blendFieldParamTable();

/// One input of an operation. `select` (per vertex) and `faceClass` (per face) as
/// computeSelection returns them. The donor of a Replace must already be in the receiver's
/// frame (transformCharacter).
struct BlendInput {
    core::Mesh mesh;
    std::vector<double> select;
    std::vector<FaceClass> faceClass;
};

/// Mean edge length of `mesh` over its polygon edges (each face's edges; a shared edge twice).
/// 0 for an empty mesh.
double averageEdgeLength(const core::Mesh& mesh);

/// Field faces (step 1 above) of one input, ascending. `operation` Remove/Detach select the
/// closing rule, Replace the blended rule. ringRadius in mesh units (ringVoxels x voxel).
/// Throws core::InputError when select or faceClass have the wrong size.
std::vector<core::Index> fieldFaces(const BlendInput& input, Operation operation, double ringRadius);

/// Interpolation weights on polygon `face` of `mesh` at the point of the polygon closest to
/// `p`, by Fig. 4.15c: a triangle by its barycentric coordinates; a polygon of n > 3 corners
/// split into n triangles (barycentre, corner k, corner k+1), the barycentre carrying 1/n of
/// its weight to every corner. weights[k] belongs to mesh.face(face)[k] (resized to n; sum 1,
/// all >= 0). Returns the distance from p to that closest point; `closest` receives it.
double polygonWeights(const core::Mesh& mesh, std::size_t face, const core::Vec3& p, std::vector<double>& weights,
                      core::Vec3* closest = nullptr);

/// Where a point of the field comes from, per input.
struct FieldOrigin {
    std::int32_t face = -1;   ///< closest field face of that input, -1 when none near
    double distance = 0.0;    ///< to that face (mesh units)
    double select = 0.0;      ///< S_i at the point (0 when face is -1)
};

struct FieldStatistics {
    double voxelSize = 0.0;  ///< mesh units
    double bandVoxels = 0.0;
    std::array<std::size_t, 2> fieldFaces{0, 0};      ///< per input
    std::array<std::size_t, 2> activeVoxels{0, 0};    ///< of F_i
    std::size_t blendedVoxels = 0;                    ///< active voxels of F
    std::uint64_t memoryBytes = 0;  ///< held by the grids kept for queries (F and the index grids)
    double estimatedPeakBytes = 0.0;
};

class BlendField {
public:
    /// Steps 1–6. `inputs` has 1 element (operation Remove or Detach) or 2 (Replace: receiver,
    /// donor). Throws core::UsageError for a wrong input count or a parameter outside
    /// blendFieldParamTable(); core::InputError when an input's mesh is invalid, its select or
    /// faceClass sizes differ from the mesh, it has no field faces, the voxel size cannot be
    /// derived (no edges), or the memory guard refuses. Reports progress in stages ("field
    /// faces", "unsigned distance", "winding numbers", "re-extraction", "blending");
    /// a cancel throws core::Cancelled.
    BlendField(std::vector<BlendInput> inputs, Operation operation, const BlendFieldParams& params,
               core::Progress& progress);
    ~BlendField();
    BlendField(BlendField&&) noexcept;
    BlendField& operator=(BlendField&&) noexcept;
    BlendField(const BlendField&) = delete;
    BlendField& operator=(const BlendField&) = delete;

    /// Step 7: the isosurface of F at 0, counter-clockwise seen from outside (quads and
    /// triangles as volumeToMesh gives them).
    core::Mesh closedSurface() const;

    /// F at world point p (trilinear); background +-band outside the band.
    double value(const core::Vec3& p) const;
    /// Per input: closest field face near p (among the index-grid polygons of the 8 voxels
    /// around p, the nearest by exact distance; ties to the lower face index) and S_i at p.
    /// This is what the weight transfer (4.2.6, eqs. 4.13–4.14) and the stitching smoothing
    /// (4.2.4) query at the final vertices. Thread-safe.
    std::array<FieldOrigin, 2> origin(const core::Vec3& p) const;

    const std::vector<BlendInput>& inputs() const;
    const std::vector<core::Index>& fieldFaceList(int input) const;
    FieldStatistics statistics() const;

private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

/// The blend region of the isosurface (step 7) with per-vertex origins.
struct BlendSurface {
    core::Mesh closed;   ///< the whole isosurface of F
    /// Its faces none of whose vertices is deleted (step 7: a preserved origin polygon, for a
    /// Replace within a voxel), in components holding new surface; vertices compacted.
    core::Mesh surface;
    std::vector<core::Index> closedVertex;    ///< per surface vertex: its index in `closed`
    std::vector<std::int8_t> originInput;     ///< per surface vertex: input of the origin polygon (-1: none)
    std::vector<std::array<FieldOrigin, 2>> origins;  ///< per surface vertex: BlendField::origin
};

/// Step 7 with the refinement. Reports "isosurface" and "refining".
BlendSurface extractBlendSurface(const BlendField& field, core::Progress& progress);

} // namespace fresa::composer
