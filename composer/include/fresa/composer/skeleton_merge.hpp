// Fresa — the resulting skeleton of a SkinMixer remove, detach or replace, with the joint mappings (seed 4.2.1).
//
// SPDX-License-Identifier: GPL-3.0-or-later
//
// Seed 4.2.1: a Remove keeps the joints that do not descend from the selected joint, a
// Detach keeps the selected joint's subtree, a Replace does a Remove on the receiving
// character and a Detach on the donor and merges the two selected joints into one whose
// rest pose is the average of the two. Which joints survive is k(j) of selection.hpp
// (survivingJoints), so the skeleton and the select values always agree: in a Remove the
// selected joint j is lost (its bone deforms the part cut off), in a Detach it is kept and
// becomes a root.
//
// The result also carries, for each input, the partial joint mapping gamma_i "inferred by
// construction during the skeleton creation" (seed 4.2.6): result joint -> input joint, or
// -1 when the result joint does not come from that input. completeJointMapping fills the
// gaps with the heuristic of eqs. 4.9–4.12, as the skinning weight transfer needs.
//
// Conventions are character.hpp's: 4x4 affine rest poses acting on column vectors, lengths in
// the characters' unit (mm for fabrication), one model frame. A Replace moves the donor into
// the receiver's model frame by `ResultSkeleton::donorTransform` (see donorTransform()); apply
// it to the donor's mesh with transformCharacter() before computing its fields.
#pragma once

#include "fresa/composer/character.hpp"
#include "fresa/composer/selection.hpp"

#include <array>
#include <vector>

namespace fresa::composer {

/// The user's adjustment of a replaced part after the automatic alignment (seed 4.1: "the
/// user can then translate, rotate and scale it"). Rotation and scale act about the merged
/// joint's position, then the translation is applied. Identity by default.
struct DonorPlacement {
    Eigen::Vector3d translation = Eigen::Vector3d::Zero();  ///< model frame of the receiver, character units (mm)
    /// Rotation angles in degrees about the receiver model frame's X, Y, Z axes, applied in
    /// that order (R = Rz * Ry * Rx), about the joint position.
    Eigen::Vector3d rotationDegrees = Eigen::Vector3d::Zero();
    double scale = 1.0;  ///< uniform, about the joint position; > 0
};

struct ResultSkeleton {
    /// The resulting joint tree in the order described at each function (the inputs' order,
    /// so a parent need not come before its children); parent indices refer to this vector. localRest, globalRest and inverseBind are set (see the .cpp).
    std::vector<Joint> joints;
    /// gamma_1 (index 0: the operated character, the receiver of a Replace) and gamma_2
    /// (index 1: the donor of a Replace; empty for Remove and Detach): per result joint, the
    /// input joint it comes from, or -1. Injective where not -1.
    std::array<std::vector<int>, 2> mapping;
    int mergedJoint = -1;  ///< Replace: index of the merged joint; -1 otherwise
    /// Replace: donor model frame -> receiver model frame (alignment then placement).
    /// Identity for Remove and Detach.
    Matrix4 donorTransform = Matrix4::Identity();
};

/// Remove or Detach on one character (op.operation must not be Replace). Joint names are
/// kept. Throws core::UsageError (via survivingJoints) when op.joint is out of range, a root
/// or a leaf; core::UsageError for Replace.
ResultSkeleton resultSkeleton(const Character& character, const JointOperation& op);

/// The donor transform of a Replace: T = Tr(t) * Tr(p) * R * (s I) * Tr(-p) * A * B^-1, where
/// A = receiver.joints[receiverJoint].globalRest, B = donor.joints[donorJoint].globalRest,
/// p = A's translation, t, R, s from `placement`. With the identity placement the donor
/// joint's moved rest pose T * B equals A (the two joints' rest poses match). Throws
/// core::UsageError when a joint index is out of range, B is singular or scale <= 0.
Matrix4 donorTransform(const Character& receiver, int receiverJoint, const Character& donor, int donorJoint,
                       const DonorPlacement& placement = {});

/// Replace: Remove of receiverJoint on `receiver`, Detach of donorJoint on `donor`, the two
/// joints merged (seed 4.2.1). Result order: the receiver's surviving joints in index order
/// with the merged joint at receiverJoint's place, then the donor's surviving joints other
/// than donorJoint in index order. The merged joint takes the receiver joint's name and
/// parent, the donor joint's children, and the average of the receiver's rest pose and the
/// moved donor rest pose (translations averaged, rotations by quaternion slerp at 1/2,
/// stretch matrices of the polar decompositions averaged); its inverseBind is the inverse of
/// that average. Donor joints are moved by donorTransform (globalRest T*G, inverseBind
/// IB*T^-1). A donor name already used gets the suffix "_2" (or "_3", ...). Throws
/// core::UsageError for a root, leaf or out-of-range joint of either character.
ResultSkeleton replaceSkeleton(const Character& receiver, int receiverJoint, const Character& donor, int donorJoint,
                               const DonorPlacement& placement = {});

/// Average of two rest poses as replaceSkeleton defines it. Precondition: affine, with
/// non-singular linear parts.
Matrix4 averageRestPose(const Matrix4& a, const Matrix4& b);

/// A copy of `character` moved by the affine T: mesh vertices p -> T p, every globalRest
/// G -> T G, root localRest likewise, inverseBind IB -> IB T^-1. Weights unchanged.
/// Throws core::UsageError when T is not finite or singular.
Character transformCharacter(const Character& character, const Matrix4& transform);

/// Weights of eq. 4.9: alpha_T (topology, eq. 4.10), alpha_G (geometry, eq. 4.11), alpha_M
/// (priority to unmatched input joints, eq. 4.12). Seed 4.2.6: 0.45, 0.05, 0.50.
struct JointMatchingParams {
    double topology = 0.45;
    double geometry = 0.05;
    double unmatched = 0.50;
};

/// Completes a partial mapping gamma (result joint -> input joint or -1) of `result` onto
/// `input` with the greedy heuristic of seed 4.2.6: repeatedly assign gamma(j) = q for the
/// unmapped result joint j and input joint q maximising eq. 4.9 (ties: smallest j, then
/// smallest q). Bone directions use the globalRest translations; a joint without parent
/// (children) contributes 0 to that half of G, and f(a, b) of eq. 4.10 is 0 when a or b is
/// missing. Afterwards every entry is >= 0 (not necessarily injective when the input has
/// fewer joints). `inputTransform` moves the input's rest poses into the result's frame
/// (the donorTransform for the donor of a Replace). O(J^2 Q) per joint assigned.
std::vector<int> completeJointMapping(const std::vector<Joint>& result, std::vector<int> partial,
                                      const std::vector<Joint>& input,
                                      const Matrix4& inputTransform = Matrix4::Identity(),
                                      const JointMatchingParams& params = {});

} // namespace fresa::composer
