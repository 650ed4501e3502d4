// Fresa — the whole SkinMixer pipeline: queued remove / detach / replace operations on several characters, performed together (seed 4.2, 4.2.7).
//
// SPDX-License-Identifier: GPL-3.0-or-later
//
// compose() runs the stages of selection.hpp, skeleton_merge.hpp, blend_field.hpp,
// stitch.hpp and weight_transfer.hpp for a queue of operations and joins the results into
// one character, as seed 4.2.7 describes: "each operation is performed separately ... we
// generate and manipulate a separate volumetric field for each remove, detach or replace
// operation", border stitching and weight blending are per operation too, and "the final
// preserved faces in the input mesh and the final new surface ... are found by gathering
// and joining together the information of each field".
//
// Order and combination of several operations (the seed leaves the details open):
//  1. Placement. Every Replace makes its donor hang below its receiver; the inputs must form
//     one tree this way: exactly one input (the "base") is the donor of no Replace, every
//     other input is the donor of exactly one, no cycles, and every input takes part in some
//     operation. Inputs are placed from the base down (breadth first, Replaces in queue
//     order): a donor is moved by donorTransform(placed receiver, joint, donor, joint,
//     placement) with transformCharacter, so chains (C replaces an arm of B, B replaces a leg
//     of A) land in A's frame. The base is not moved (its vertices stay bit-exact).
//  2. Per operation, on the placed characters, in queue order: computeSelection (its own
//     hardness), BlendField, extractBlendSurface, stitchBoundaries, and transferSkinWeights
//     onto that operation's own skeleton (seed 4.2.1 for that operation alone). A Remove or
//     Detach none of whose faces is blended (every face preserved or discarded: rigid
//     components cut between separate meshes, e.g. BCN_Epileptic's head at B_Root_Neck_H)
//     skips the field and the stitching: its result is its preserved faces (a warning when
//     preserved borders then meet discarded faces and stay open). Operations
//     never see each other's faces: the seed's reason ("multiple operations on the same
//     models without having any interference in the field operations").
//  3. Joining. Joint k(j) of an input is the AND over the operations on it (a joint survives
//     the queue when it survives each operation). A face of an input is kept when every
//     operation on that input preserves it (FaceClass::Preserved after the regularisation);
//     the operations' stitched surfaces are appended, their border corners mapped to the kept
//     input vertices by provenance (StitchedMesh::vertexInput / sourceVertex). An operation
//     whose new surface ends on a vertex that another operation discards (operations on
//     consecutive joints, or hardness near +-1: the case the seed does not handle either)
//     keeps that vertex; ComposeStatistics::conflictVertices counts them (and a warning). A
//     connected piece of new surface none of whose seam vertices is kept (a remove inside a
//     part a detach or replace of the same input cuts away) is dropped (droppedNewTriangles).
//  4. The skeleton of the whole queue (seed 4.2.1 generalised): the base's surviving joints
//     in index order, a Replace's merged joint at the receiver joint's place (receiver name
//     and parent, the donor joint's children, averageRestPose of both rest poses, inverseBind
//     its inverse), then each donor's surviving joints other than the merged one, in placement
//     order. Donor names already used get "_2", "_3"... For one operation this is exactly
//     resultSkeleton / replaceSkeleton. The result must be one tree (else UsageError).
//  5. Weights. Input joint q of input i goes to the final joint made from it; a lost q (lost
//     in another operation) to its nearest surviving ancestor, else to the surviving joint
//     nearest along the bones (breadth first: parent, then children in index order), else it
//     is dropped. Kept vertices take their input row through that map (bit-exact values when
//     the map is one-to-one); new vertices take their operation's transferred row (eq. 4.13 /
//     4.14), its joints mapped the same way. Then the leaf rule of seed 4.2.6 on the final
//     skeleton, duplicates merged, the WeightTransferParams::maxInfluences largest kept, and a
//     per-vertex normalisation (skipped when the sum is within 1e-12 of 1).
//
// The result's mesh: the kept faces of each input in placement order (each input's kept
// vertices in ascending original index; positions and corner order as in the placed input),
// then each operation's stitched triangles with its new vertices. The new surface is
// triangles: the quad retopology of the blended region (seed 4.2.5, "BQ") is not done yet.
//
// Units: lengths in the characters' unit (the file's; mm for fabrication). Deterministic:
// every stage is; operations run one after the other.
#pragma once

#include "fresa/composer/blend_field.hpp"
#include "fresa/composer/character.hpp"
#include "fresa/composer/selection.hpp"
#include "fresa/composer/skeleton_merge.hpp"
#include "fresa/composer/stitch.hpp"
#include "fresa/composer/weight_transfer.hpp"
#include "fresa/core/mesh.hpp"
#include "fresa/core/params.hpp"
#include "fresa/core/progress.hpp"

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace fresa::composer {

/// One queued operation. Remove and Detach use `input` and `joint`; Replace removes `joint`'s
/// subtree from `input` (the receiver) and detaches `donorJoint`'s subtree of `donorInput`.
struct ComposeOperation {
    Operation operation = Operation::Remove;
    int input = 0;        ///< index into compose()'s inputs
    int joint = -1;       ///< joint index of that input: neither a root nor a leaf
    /// h of eq. 4.2 in (-1, 1); empty: ComposeParams::selection.hardness. For a Replace, the
    /// receiver's.
    std::optional<double> hardness;
    int donorInput = -1;  ///< Replace: the donor input
    int donorJoint = -1;  ///< Replace: its joint, neither a root nor a leaf
    std::optional<double> donorHardness;  ///< Replace: the donor's h; empty: same as `hardness`
    DonorPlacement placement;  ///< Replace: the user's move after the automatic alignment
};

/// "remove:BCN_Epileptic:B_Neck" style text of an operation, with the inputs' names.
std::string describeOperation(const ComposeOperation& op, const std::vector<Character>& inputs);

struct ComposeParams {
    /// The selection (seed 4.2.2–4.2.3). Its hardness is the default of the operations'.
    SelectionParams selection;
    BlendFieldParams field;       ///< per-operation fields (seed 4.2.3); voxel 0: seed 4.2.7's rule
    StitchParams stitch;          ///< seed 4.2.4
    WeightTransferParams weights; ///< seed 4.2.6 (its threshold is set from field.threshold)
    JointMatchingParams matching; ///< eqs. 4.9–4.12
};

/// Seconds per stage, the columns of seed Table 4.1.
struct StageTimes {
    double selection = 0.0;  ///< select values and face classes (4.2.2–4.2.3; in the paper's FE)
    double fields = 0.0;     ///< FE: field extraction and blending (BlendField)
    double surface = 0.0;    ///< SB: isosurface, refinement and boundary stitching (4.2.3–4.2.4)
    /// BQ: quadrangulation (4.2.5). Not implemented: always 0. (The paper's BQ also holds the
    /// border attaching, which is in `surface` here.)
    double quadrangulation = 0.0;
    double weights = 0.0;    ///< WB: skinning weight blending (4.2.6)
    double total = 0.0;      ///< of the operation (compose's: everything, placement and joining too)
};

struct OperationStatistics {
    std::string text;  ///< describeOperation
    StageTimes times;
    std::size_t preservedFaces = 0, blendedFaces = 0, discardedFaces = 0;  ///< summed over its inputs
    FieldStatistics field;
    StitchStatistics stitch;
    WeightTransferStatistics weights;
    std::size_t newVertices = 0, newTriangles = 0;
};

struct ComposeStatistics {
    std::vector<OperationStatistics> operations;  ///< in queue order
    StageTimes times;           ///< sums of the operations', total = the whole compose()
    double joinSeconds = 0.0;   ///< placement, skeleton and joining
    std::size_t keptFaces = 0;          ///< input faces in the result
    std::size_t keptVertices = 0;
    std::size_t newVertices = 0, newTriangles = 0;
    std::size_t conflictVertices = 0;   ///< see step 3 of the file comment
    std::size_t droppedNewTriangles = 0;  ///< new-surface components lying wholly in parts other operations discard
    std::size_t remappedWeightRows = 0; ///< kept rows whose joints did not map one-to-one
    std::uint64_t peakMemoryBytes = 0;  ///< process peak resident memory (VmHWM) at the end; 0 if unknown
    std::vector<std::string> warnings;
};

/// Where each part of the result comes from.
struct ComposeProvenance {
    std::vector<std::int32_t> vertexInput;   ///< per result vertex: input index, -1 for a new vertex
    std::vector<std::int32_t> sourceVertex;  ///< per result vertex: vertex of that input, -1 for new
    std::vector<std::int32_t> vertexOperation;  ///< per result vertex: operation that made it, -1 for kept
    std::vector<std::int32_t> faceInput;     ///< per result face: input index, -1 for a new triangle
    std::vector<std::int32_t> sourceFace;    ///< per result face: face of that input, -1 for new
    std::size_t keptFaces = 0;               ///< faces [0, keptFaces) are input faces
    /// Per result joint: input and joint it is made from (the receiver's for a merged joint).
    std::vector<std::int32_t> jointInput, sourceJoint;
    /// Per input: its placement transform (identity for the base).
    std::vector<Matrix4> placement;
    int baseInput = 0;
};

struct ComposeResult {
    Character character;  ///< name: the base input's name + "_composed"
    ComposeProvenance provenance;
    ComposeStatistics statistics;
};

/// Runs the queue (see the file comment). `inputs` are validated characters with normalised
/// weights (loadCharacter gives them). Throws core::UsageError when the queue is empty, an
/// input or joint index is out of range, a joint is a root or a leaf (naming operation,
/// input and joint), a hardness is outside (-1, 1), the inputs do not form one tree through
/// the Replaces, an input takes part in no operation, the result has more than one root, or
/// a parameter is outside its table; core::InputError from the stages (no field faces, the
/// field memory guard, ...) prefixed with the operation. Reports per operation ("operation
/// k/n: select values", "fields", "surface", "weights") and "joining"; a cancel throws
/// core::Cancelled.
ComposeResult compose(std::vector<Character> inputs, const std::vector<ComposeOperation>& ops,
                      const ComposeParams& params, core::Progress& progress);

/// The skeleton of a queue (step 4 of the file comment) on placed inputs, with per input
/// the final joint of each input joint (-1: lost). Exposed for the tests and the GUI
/// preview. Throws core::UsageError as compose() for joints and a forest result.
struct QueueSkeleton {
    std::vector<Joint> joints;
    std::vector<std::vector<int>> finalJoint;  ///< [input][input joint] -> result joint or -1
    std::vector<std::int32_t> jointInput, sourceJoint;  ///< per result joint
};
QueueSkeleton queueSkeleton(const std::vector<Character>& placedInputs, const std::vector<ComposeOperation>& ops,
                            const std::vector<int>& placementOrder);

/// The `count` joint names of `character` nearest to `name` (case-insensitive edit distance,
/// ties by joint index), for "no joint X; nearest: ..." messages.
std::vector<std::string> nearestJointNames(const Character& character, const std::string& name,
                                           std::size_t count = 5);

// ---------------------------------------------------------------------------------------
// Fabrication export: the composed surface in rest pose as a closed, manifold triangle mesh.

struct FabricationParams {
    /// Voxel edge of the re-meshing (mesh units, mm). 0: the bounding box's longest side / 128
    /// (the field is dense across the body: halving the voxel costs 8x; about 5 s on BCN_Epileptic).
    double voxelSize = 0.0;
    double memoryLimitGiB = 4.0;  ///< refuse (core::InputError) above this estimated peak
    /// Closed components to keep: "all", or "largest" (by triangles: one piece to mill).
    std::string components = "all";
    /// Throw core::InputError instead of returning a mesh with open or non-manifold edges.
    bool requireClosed = true;
};

/// Flags --fabrication-voxel-size, --fabrication-memory-limit, --fabrication-components,
/// --fabrication-require-closed.
const core::ParamTable<FabricationParams>& fabricationParamTable();

struct FabricationReport {
    double voxelSize = 0.0;
    std::size_t inputComponents = 0;  ///< connected components of the composed mesh
    std::size_t inputBorderEdges = 0; ///< its open edges (holes), closed by the re-meshing
    std::size_t components = 0;       ///< closed components of the output
    std::size_t borderEdges = 0, nonManifoldEdges = 0;  ///< of the output: 0 and 0 unless the voxels are too coarse
    std::size_t droppedTriangles = 0; ///< of the components not kept (components = largest)
};

/// The union of the composed surface's components as one closed triangle mesh, by re-meshing
/// the inside of its generalised winding number (the BlendField machinery of blend_field.hpp
/// with every face a field face: unsigned distance, sign from the fast winding number
/// w > 1/2, so holes are closed and overlapping components are united; then the
/// re-extraction, a level set, and its isosurface by volumeToMesh), fan-triangulated.
/// The input is the mesh in rest (bind) pose, any polygons, open or not. Output units and
/// frame are the input's. The output has no border and no non-manifold edge for a voxel
/// size below the thinnest part (the report counts them, so callers can refuse).
/// Throws core::InputError for an empty mesh, the memory guard, or (requireClosed) an output
/// with open or non-manifold edges; core::UsageError for
/// parameters out of range.
core::Mesh fabricationMesh(const core::Mesh& composed, const FabricationParams& params, core::Progress& progress,
                           FabricationReport* report = nullptr);

} // namespace fresa::composer
