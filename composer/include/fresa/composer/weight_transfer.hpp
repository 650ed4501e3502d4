// Fresa — SkinMixer's skinning weight transfer onto the resulting mesh (seed 4.2.6, eqs. 4.13–4.14).
//
// SPDX-License-Identifier: GPL-3.0-or-later
//
// After a Remove, Detach or Replace the resulting character has a new skeleton (ResultSkeleton,
// skeleton_merge.hpp) and a new mesh made of preserved vertices of the inputs and new
// vertices (the blend surface of blend_field.hpp, stitched). Seed 4.2.6: "for these
// preserved pairs, we simply transfer the corresponding skinning weight values", and the new
// surface interpolates the inputs' weights at the origin polygon of the distance field and
// blends them by the select values. This file does both, in this order:
//
//  1. Joint transfer maps (jointTransferMap), one per input: where the weight of each input
//     joint q goes in the result, through the complete mapping gamma_i (result joint ->
//     input joint, completeJointMapping of eqs. 4.9–4.12):
//     - q in the image of gamma_i: to the result joints r with gamma_i(r) = q, shared equally
//       (the seed's mappings are injective, so this is one joint with the whole weight; a
//       shared joint happens only when the input has fewer joints than the result, and the
//       sharing keeps the input's total weight instead of counting it twice);
//     - q not in the image (a joint that did not survive and was not matched): to the nearest
//       ancestor of q that is in the image (a Remove: the removed subtree goes to the parent
//       of the operated joint); when no ancestor is (a Detach: the joints above the detached
//       subtree), to the joint of the image nearest to q along the skeleton's bones (ties:
//       the first found by a breadth-first search visiting the parent, then the children in
//       index order; for a Detach it is the detached joint); when q's tree has no joint of the
//       image, q's weight is dropped (and the per-vertex normalisation rescales the rest).
//     - Leaf rule (seed 4.2.6, after eq. 4.14): a result joint that is a leaf of the result
//       skeleton but comes (ResultSkeleton::mapping, the partial mapping by construction)
//       from a joint with children in its input (a Remove: the parent of the operated joint
//       when that was its only child) is "decorative" and should not deform: its weight is
//       accumulated into its result parent (when it has one). This applies to every
//       vertex, preserved or new, so the two agree across the seam. `leafWeightsToParent`
//       turns it off.
//  2. Preserved vertices (VertexSource::preserved): input i's weight row of vertex v mapped
//     through map i. When every joint of the row maps one-to-one (the usual case), the
//     weights are copied bit for bit.
//  3. New vertices (VertexSource::created): BlendField::origin at the vertex position gives,
//     per input, the closest field face and S_i. W~_i = the input's weights interpolated on
//     that face at the closest point (polygonWeights, Fig. 4.15c), mapped by map i. Then
//     - one input (Remove, Detach), eq. 4.14: W = W~_1;
//     - two inputs (Replace), eq. 4.13 with the borderline cases of the field blending
//       (eqs. 4.5–4.7, threshold t): S1 >= t, S2 < t: W~_1; S1 < t, S2 >= t: W~_2;
//       S1, S2 <= 1 - t: (W~_1 + W~_2) / 2; otherwise (S1 W~_1 + S2 W~_2) / (S1 + S2).
//       An input without an origin face there (face -1) is left out: the other's W~ is used.
//       Eq. 4.13 is used in the union mode of seed 4.4.2 too (the seed gives no other rule).
//  4. Vertices left without weights — a new vertex with no origin face in any input, or
//     whose interpolated weights are all zero (unweighted input corners), or a preserved
//     vertex whose input row is empty or entirely dropped — take the final weights of the
//     weighted vertex nearest along the final mesh's edges (multi-source Dijkstra on edge
//     lengths: the weights follow the surface, not jump across a gap between legs; ties: the
//     lower index of the weighted vertex); a vertex in a connected component without any
//     weighted vertex takes those of the nearest weighted vertex in space (brute force over
//     the weighted vertices, ties: lower index).
//  5. Per-vertex normalisation (seed 4.2.6: sum_j W(v, j) = 1): duplicate joints merged,
//     zero weights dropped, sorted by decreasing weight (ties: increasing joint index), cut
//     to the `maxInfluences` largest (default 4: the glTF writer stores one JOINTS_0 /
//     WEIGHTS_0 set of 4 and would otherwise cut on export; SkinWeights itself has no cap),
//     then divided by the sum unless the sum is already within 1e-12 of 1 (so copied rows
//     stay bit-exact). Every row of the result is non-empty, non-negative, finite and sums to
//     1 within 1e-12.
//
// Units: positions in the meshes' unit (mm for fabrication); weights are dimensionless.
// All inputs must be in the result's model frame (the donor of a Replace moved by
// transformCharacter with ResultSkeleton::donorTransform), as the BlendField's inputs are.
// Determinism: every vertex row is computed independently (TBB over vertices, each row
// written once), the fill-in is serial; same input -> same output bit for bit.
#pragma once

#include "fresa/composer/blend_field.hpp"
#include "fresa/composer/character.hpp"
#include "fresa/composer/skeleton_merge.hpp"
#include "fresa/core/mesh.hpp"
#include "fresa/core/params.hpp"
#include "fresa/core/progress.hpp"

#include <array>
#include <cstdint>
#include <span>
#include <vector>

namespace fresa::composer {

struct WeightTransferParams {
    /// t of eqs. 4.5–4.7 applied to the weights (seed: 0.99), in (0.5, 1]. Pass the BlendField's
    /// BlendFieldParams::threshold (the seed uses one t for the field and the weights), which
    /// is why it is not in weightTransferParamTable: --blend-threshold is the one flag for it.
    double threshold = 0.99;
    /// Influences kept per vertex, the largest ones (then renormalised); 0: no cap. Default 4,
    /// the glTF JOINTS_0 / WEIGHTS_0 set the writer stores.
    int maxInfluences = 4;
    /// The leaf rule of seed 4.2.6 (see the file comment).
    bool leafWeightsToParent = true;
};

/// Flags --max-influences, --leaf-weights-to-parent.
const core::ParamTable<WeightTransferParams>& weightTransferParamTable();

/// Where a vertex of the final mesh comes from.
struct VertexSource {
    std::int32_t input = -1;  ///< preserved: the input (0: receiver / the operated character, 1: donor); -1: new
    core::Index vertex = 0;   ///< preserved: the vertex index in that input's mesh

    static VertexSource preserved(int input, core::Index vertex) { return {input, vertex}; }
    static VertexSource created() { return {-1, 0}; }
    bool isNew() const { return input < 0; }
    bool operator==(const VertexSource&) const = default;
};

/// The complete mappings gamma_1, gamma_2 of `skeleton` onto the inputs (completeJointMapping
/// with its default eq. 4.9 weights unless given), starting from skeleton.mapping. `inputs`
/// has 1 (Remove, Detach) or 2 (Replace) elements, already in the result's frame (so the
/// identity input transform is used). The second array entry stays empty for one input.
/// Throws core::UsageError when the counts do not match skeleton.mapping.
std::array<std::vector<int>, 2> completeMappings(const ResultSkeleton& skeleton,
                                                 std::span<const Character* const> inputs,
                                                 const JointMatchingParams& params = {});

/// The leaf rule of step 1: per result joint, the result joint that receives its weight —
/// its parent for a leaf of the result whose construction source (skeleton.mapping of any
/// input) has children in that input, itself otherwise (and always itself when
/// `leafWeightsToParent` is false). Throws core::InputError when skeleton.mapping does not
/// fit `inputs` or a parent index is out of range.
std::vector<int> weightTargets(const ResultSkeleton& skeleton, std::span<const Character* const> inputs,
                               bool leafWeightsToParent);

/// Step 1 for one input: map[q] = the result joints (Influence::joint) and shares
/// (Influence::weight, summing to 1; empty when q's weight is dropped) of input joint q, in
/// increasing result joint order. `gamma`: the complete mapping (one entry per result joint,
/// each in [0, #input joints)); `targets`: weightTargets (same size). Throws
/// core::InputError when a size or an entry is out of range.
std::vector<std::vector<Influence>>
jointTransferMap(const std::vector<int>& gamma, const std::vector<Joint>& inputJoints, const std::vector<int>& targets);

struct WeightTransferStatistics {
    std::size_t vertices = 0;        ///< rows of the result
    std::size_t copied = 0;          ///< preserved vertices with weights from their input row
    std::size_t copiedExactly = 0;   ///< of those, rows equal bit for bit to the input row (joints renamed)
    std::size_t blended = 0;         ///< new vertices weighted by eq. 4.13 / 4.14
    std::size_t blendedBoth = 0;     ///< of those, Replace vertices mixing both inputs (eq. 4.4 or 4.7 branch)
    std::size_t noOrigin = 0;        ///< new vertices without an origin face in any input
    std::size_t noWeights = 0;       ///< other vertices whose transferred weights were all zero
    std::size_t filledAlongEdges = 0;  ///< noOrigin + noWeights vertices filled through the mesh edges
    std::size_t filledBySpace = 0;     ///< ... filled from the nearest weighted vertex in space
    std::size_t truncated = 0;       ///< rows cut to maxInfluences
    double maxTruncatedWeight = 0.0; ///< largest weight fraction cut from one row
    std::size_t renormalised = 0;    ///< rows divided by their sum (|sum - 1| > 1e-12)
    std::size_t redirectedLeaves = 0;  ///< result joints whose weight went to the parent (leaf rule)
    std::array<std::size_t, 2> droppedJoints{0, 0};  ///< per input: joints whose weight had no target
};

struct WeightTransferResult {
    SkinWeights weights;  ///< one row per mesh vertex, joint indices into ResultSkeleton::joints
    WeightTransferStatistics stats;
};

/// Steps 1–5 above. Arguments:
/// - `skeleton`: the result skeleton; `gamma`: its complete mappings (completeMappings), one
///   per input (gamma[1] empty for one input);
/// - `inputs`: the input characters (1 or 2, as skeleton.mapping), in the result's frame, with
///   one weight row per vertex (normalised: normaliseWeights);
/// - `mesh`: the final mesh (positions of the new vertices; its edges for step 4);
/// - `sources`: one per mesh vertex;
/// - `field`: the operation's BlendField, whose inputs' meshes must be the characters'
///   (same vertices and faces); may be null when no vertex is new.
/// Throws core::InputError when sizes disagree (naming the element), a preserved source
/// names a missing input or vertex, a mapping entry is out of range, the field's meshes
/// differ from the characters', a new vertex exists without a field, or no vertex at all
/// receives a weight; core::UsageError for parameters out of range or a wrong input count.
/// Reports "joint maps", "preserved vertices", "new vertices", "fill-in", "normalising";
/// a cancel throws core::Cancelled.
WeightTransferResult transferSkinWeights(const ResultSkeleton& skeleton, const std::array<std::vector<int>, 2>& gamma,
                                         std::span<const Character* const> inputs, const core::Mesh& mesh,
                                         std::span<const VertexSource> sources, const BlendField* field,
                                         const WeightTransferParams& params, core::Progress& progress);

} // namespace fresa::composer
