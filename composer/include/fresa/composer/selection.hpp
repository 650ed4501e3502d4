// Fresa — vertex select values and preserved/discarded faces of a SkinMixer operation (seed 4.2.2–4.2.3).
//
// SPDX-License-Identifier: GPL-3.0-or-later
//
// An operation on joint j of a character (seed 4.1): Remove drops the skeletal component
// that descends from j, Detach keeps only that component, Replace is a Remove on the
// receiving character and a Detach on the donor (seed 4.2.1). For one character and one
// operation this file computes, in order:
//  1. k(j') for every joint (seed 4.2.1): 1 when the joint survives. The subtree of j
//     (j and its descendants) survives a Detach and is lost in a Remove. j itself counts in
//     the subtree because the bone from j to its children deforms the part being cut off
//     (an arm cut at the shoulder loses the upper arm, whose vertices the shoulder moves).
//  2. The weight function w(v) = sum_j W(v, j) k(j) (eq. 4.1).
//  3. Laplacian smoothing of w on the vertices with 1 - t < w < t (t = 0.99), the others
//     held fixed: `smoothingIterations` damped Jacobi steps w(v) <- (w(v) + mean of w over
//     v's neighbours) / 2 (polygon edges, uniform weights; the damping stops the
//     oscillation plain averaging has on bipartite quad meshes). The seed gives no count.
//  4. The select value s(v) = w(v)^((1 - o) / o), o = (h + 1) / 2 (eq. 4.2); h > 0 raises
//     the values (more surface kept), h < 0 lowers them, h = 0 gives s = w.
//  5. Rigid components (eq. 4.3): a connected component of the mesh (vertices joined by
//     faces) is rigid iff 1 - r <= w_min and w_max >= r (r = 0.8), w_min and w_max over its
//     vertices of w as eq. 4.1 defines it (before smoothing: rigidity is a property of the
//     skinning weights, and smoothing a component with no fixed vertex flattens it). A rigid component is kept whole (every s = 1) when the mean of
//     its vertices' s is > 0.5, discarded whole (every s = 0) otherwise. The rule is applied
//     as the seed writes it: it is not symmetric in w and 1 - w.
//  6. Faces (seed 4.2.3): preserved when the mean s of its vertices is 1, discarded when it
//     is 0 (both within `selectEpsilon`), the others blended. The preserved set is then
//     regularised by a morphological opening and then a closing ([CKS00]) on the face
//     adjacency (faces sharing an edge; at a non-manifold edge all its faces are
//     neighbours; a missing neighbour at a border edge does not erode), each of
//     `morphologyIterations` erosions/dilations; the discarded set likewise, among the faces
//     the regularised preserved set left.
#pragma once

#include "fresa/composer/character.hpp"
#include "fresa/core/params.hpp"
#include "fresa/core/progress.hpp"

#include <cstdint>
#include <span>
#include <vector>

namespace fresa::composer {

enum class Operation { Remove, Detach, Replace };

/// Which side of a Replace a character is on: the receiver loses j's subtree (as in a
/// Remove), the donor keeps only it (as in a Detach). Ignored for Remove and Detach.
enum class ReplaceRole { Receiver, Donor };

const char* operationName(Operation op);

/// The defaults are the seed's where it gives one (t, r; h = 0 gives s = w).
struct SelectionParams {
    /// t of seed 4.2.2: w is smoothed only where 1 - t < w < t. In (0.5, 1).
    double threshold = 0.99;
    /// r of eq. 4.3, the rigidity factor. In [0.5, 1].
    double rigidity = 0.8;
    /// h of eq. 4.2, the hardness, in (-1, 1).
    double hardness = 0.0;
    /// Jacobi steps of the Laplacian smoothing of w (seed 4.2.2 gives no count).
    int smoothingIterations = 10;
    /// Erosions (then dilations) of the opening, and dilations (then erosions) of the
    /// closing, of the preserved and discarded face sets (seed 4.2.3 gives no size).
    int morphologyIterations = 1;
    /// A face's mean select value counts as 1 (0) when within this of 1 (0).
    double selectEpsilon = 1e-9;
    /// Apply the rigid-component rule (eq. 4.3).
    bool rigidComponents = true;
};

/// Flags --threshold, --rigidity, --hardness, --smoothing-iterations,
/// --morphology-iterations, --select-epsilon, --rigid-components.
const core::ParamTable<SelectionParams>& selectionParamTable();

struct JointOperation {
    Operation operation = Operation::Remove;
    int joint = -1;  ///< index into Character::joints; neither a root nor a leaf
    ReplaceRole role = ReplaceRole::Receiver;  ///< Replace only
};

enum class FaceClass : std::uint8_t { Discarded = 0, Blended = 1, Preserved = 2 };

/// One connected component of the mesh (vertices joined through faces).
struct SelectionComponent {
    std::size_t vertices = 0;
    double weightMin = 0.0, weightMax = 0.0;  ///< of w (eq. 4.1, not smoothed)
    double meanSelect = 0.0;                  ///< mean s before the rigid rule
    bool rigid = false;                       ///< eq. 4.3 holds
    bool kept = false;                        ///< rigid and meanSelect > 0.5 (all s set to 1)
};

struct Selection {
    std::vector<std::uint8_t> survivingJoints;  ///< k(j) per joint (1 survives)
    std::vector<double> weight;          ///< w(v) of eq. 4.1, per vertex
    std::vector<double> smoothedWeight;  ///< w after the Laplacian smoothing
    std::vector<double> select;          ///< s(v) after eq. 4.2 and the rigid rule, in [0, 1]
    std::vector<std::int32_t> vertexComponent;  ///< component index of each vertex
    std::vector<SelectionComponent> components;
    std::vector<FaceClass> faceClass;           ///< per face, after the regularisation
    std::vector<FaceClass> rawFaceClass;        ///< per face, before it
    std::size_t preservedFaces = 0, blendedFaces = 0, discardedFaces = 0;  ///< counts of faceClass
};

/// k(j) of seed 4.2.1 (see the file comment). Throws core::UsageError naming the joint when
/// it is out of range, a root or a leaf.
std::vector<std::uint8_t> survivingJoints(const Character& character, const JointOperation& op);

/// Steps 1–6 above. Preconditions: weights normalised (normaliseWeights; vertices without
/// weights get w = 0). Throws core::InputError (naming the character) when the character has
/// no weights or not one weight row per vertex or a weight names a joint out of range;
/// core::UsageError for a root, leaf or out-of-range joint (naming it) and for parameters
/// outside selectionParamTable(). Reports "select values" and "faces" to `progress`.
Selection computeSelection(const Character& character, const JointOperation& op, const SelectionParams& params,
                           core::Progress& progress);

/// Face neighbours through shared edges, compressed rows: the neighbours of face f are
/// neighbours[start[f] .. start[f+1]), ascending, without f itself.
struct FaceAdjacency {
    std::vector<std::uint32_t> start{0};
    std::vector<std::uint32_t> neighbours;
    std::span<const std::uint32_t> of(std::size_t f) const
    {
        return {neighbours.data() + start[f], start[f + 1] - start[f]};
    }
};
FaceAdjacency faceAdjacency(const core::Mesh& mesh);

/// Morphological erosion / dilation of a face set (mask[f] != 0) on the adjacency, each
/// `iterations` times. Erosion keeps a face whose neighbours are all in the set; dilation
/// adds every face with a neighbour in it. If `allowed` is non-empty, dilation adds only
/// faces with allowed[f] != 0.
void erodeFaces(const FaceAdjacency& adjacency, std::vector<std::uint8_t>& mask, int iterations);
void dilateFaces(const FaceAdjacency& adjacency, std::vector<std::uint8_t>& mask, int iterations,
                 std::span<const std::uint8_t> allowed = {});
/// Opening (erode then dilate, within the original set: removes islands and spurs narrower
/// than 2 * iterations + 1 faces) and closing (dilate within `allowed`, then erode: fills
/// holes and gaps of that size).
void openFaces(const FaceAdjacency& adjacency, std::vector<std::uint8_t>& mask, int iterations);
void closeFaces(const FaceAdjacency& adjacency, std::vector<std::uint8_t>& mask, int iterations,
                std::span<const std::uint8_t> allowed = {});

} // namespace fresa::composer
