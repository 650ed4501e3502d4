// Fresa — the resulting skeleton of remove, detach and replace, and the joint mappings (seed 4.2.1, 4.2.6).
// SPDX-License-Identifier: GPL-3.0-or-later
#include "fresa/composer/skeleton_merge.hpp"

#include "fresa/core/error.hpp"
#include "fresa/core/params.hpp"

#include <Eigen/Geometry>
#include <Eigen/SVD>

#include <cmath>
#include <limits>
#include <numbers>
#include <set>
#include <string>

namespace fresa::composer {

namespace {

bool finite(const Matrix4& m) { return m.allFinite(); }

void checkJoint(const Character& c, int j, const char* role)
{
    if (j < 0 || j >= static_cast<int>(c.joints.size()))
        throw core::UsageError(std::string(role) + " joint index " + std::to_string(j) + " is out of range: character '" +
                               c.name + "' has " + std::to_string(c.joints.size()) + " joints");
}

/// Recomputes localRest from globalRest (parents may come after children).
void localFromGlobal(std::vector<Joint>& joints)
{
    for (auto& j : joints) {
        if (j.parent < 0) j.localRest = j.globalRest;
        else j.localRest = joints[j.parent].globalRest.inverse() * j.globalRest;
    }
}

/// Name not yet in `used`: `name`, else name_2, name_3, ...
std::string uniqueName(const std::string& name, std::set<std::string>& used)
{
    std::string out = name;
    for (int n = 2; used.count(out); ++n) out = name + "_" + std::to_string(n);
    used.insert(out);
    return out;
}

/// Polar decomposition L = R S (R a rotation, S symmetric) of a non-singular 3x3 matrix.
/// A reflection (det L < 0) is kept in S so that R stays a proper rotation.
void polar(const Eigen::Matrix3d& L, Eigen::Matrix3d& R, Eigen::Matrix3d& S)
{
    Eigen::JacobiSVD<Eigen::Matrix3d> svd(L, Eigen::ComputeFullU | Eigen::ComputeFullV);
    Eigen::Matrix3d U = svd.matrixU();
    const Eigen::Matrix3d V = svd.matrixV();
    Eigen::Vector3d sigma = svd.singularValues();
    if ((U * V.transpose()).determinant() < 0) {
        U.col(2) = -U.col(2);
        sigma(2) = -sigma(2);
    }
    R = U * V.transpose();
    S = V * sigma.asDiagonal() * V.transpose();
}

} // namespace

Matrix4 averageRestPose(const Matrix4& a, const Matrix4& b)
{
    // Identical inputs give the input back, without the rounding of the decomposition.
    if (a == b) return a;
    Eigen::Matrix3d Ra, Sa, Rb, Sb;
    polar(a.topLeftCorner<3, 3>(), Ra, Sa);
    polar(b.topLeftCorner<3, 3>(), Rb, Sb);
    Eigen::Quaterniond qa(Ra), qb(Rb);
    if (qa.dot(qb) < 0) qb.coeffs() = -qb.coeffs();  // the shorter arc
    const Eigen::Quaterniond q = qa.slerp(0.5, qb).normalized();
    Matrix4 m = Matrix4::Identity();
    m.topLeftCorner<3, 3>() = q.toRotationMatrix() * (0.5 * (Sa + Sb));
    m.topRightCorner<3, 1>() = 0.5 * (a.topRightCorner<3, 1>() + b.topRightCorner<3, 1>());
    return m;
}

Character transformCharacter(const Character& character, const Matrix4& transform)
{
    if (!finite(transform) || std::abs(transform.topLeftCorner<3, 3>().determinant()) < 1e-300)
        throw core::UsageError("transform of character '" + character.name + "' is not finite or is singular");
    Character out = character;
    const Eigen::Matrix3d L = transform.topLeftCorner<3, 3>();
    const Eigen::Vector3d t = transform.topRightCorner<3, 1>();
    for (auto& v : out.mesh.vertices) v = L * v + t;
    const Matrix4 inv = transform.inverse();
    for (auto& j : out.joints) {
        j.globalRest = transform * j.globalRest;
        if (j.parent < 0) j.localRest = transform * j.localRest;
        j.inverseBind = j.inverseBind * inv;
    }
    return out;
}

ResultSkeleton resultSkeleton(const Character& character, const JointOperation& op)
{
    if (op.operation == Operation::Replace)
        throw core::UsageError("resultSkeleton: a replace needs two characters (use replaceSkeleton)");
    const std::vector<std::uint8_t> k = survivingJoints(character, op);
    const int J = static_cast<int>(character.joints.size());
    std::vector<int> toResult(J, -1);
    ResultSkeleton out;
    out.mapping[0].clear();
    for (int j = 0; j < J; ++j) {
        if (!k[j]) continue;
        toResult[j] = static_cast<int>(out.joints.size());
        out.joints.push_back(character.joints[j]);
        out.mapping[0].push_back(j);
    }
    for (auto& j : out.joints) {
        // A surviving joint whose parent was lost becomes a root (the detached joint).
        j.parent = j.parent >= 0 ? toResult[j.parent] : -1;
    }
    localFromGlobal(out.joints);
    return out;
}

Matrix4 donorTransform(const Character& receiver, int receiverJoint, const Character& donor, int donorJoint,
                       const DonorPlacement& placement)
{
    checkJoint(receiver, receiverJoint, "receiver");
    checkJoint(donor, donorJoint, "donor");
    if (!(placement.scale > 0.0) || !std::isfinite(placement.scale))
        throw core::UsageError("replace placement scale must be positive, got " + core::formatNumber(placement.scale));
    if (!placement.translation.allFinite() || !placement.rotationDegrees.allFinite())
        throw core::UsageError("replace placement translation and rotation must be finite");
    const Matrix4& A = receiver.joints[receiverJoint].globalRest;
    const Matrix4& B = donor.joints[donorJoint].globalRest;
    if (!finite(A) || !finite(B) || std::abs(B.topLeftCorner<3, 3>().determinant()) < 1e-300)
        throw core::UsageError("replace: the rest pose of donor joint '" + donor.joints[donorJoint].name + "' of '" +
                               donor.name + "' is singular or not finite");
    const Matrix4 align = A * B.inverse();
    const Eigen::Vector3d deg = placement.rotationDegrees * (std::numbers::pi / 180.0);
    const Eigen::Matrix3d R = (Eigen::AngleAxisd(deg.z(), Eigen::Vector3d::UnitZ()) *
                               Eigen::AngleAxisd(deg.y(), Eigen::Vector3d::UnitY()) *
                               Eigen::AngleAxisd(deg.x(), Eigen::Vector3d::UnitX()))
                                  .toRotationMatrix();
    const Eigen::Vector3d p = A.topRightCorner<3, 1>();
    // Tr(t) Tr(p) R s Tr(-p) as one affine map x -> R s (x - p) + p + t.
    Matrix4 user = Matrix4::Identity();
    user.topLeftCorner<3, 3>() = placement.scale * R;
    user.topRightCorner<3, 1>() = p + placement.translation - placement.scale * (R * p);
    if (user == Matrix4::Identity()) return align;
    return user * align;
}

ResultSkeleton replaceSkeleton(const Character& receiver, int receiverJoint, const Character& donor, int donorJoint,
                               const DonorPlacement& placement)
{
    const std::vector<std::uint8_t> kr =
        survivingJoints(receiver, {Operation::Replace, receiverJoint, ReplaceRole::Receiver});
    const std::vector<std::uint8_t> kd = survivingJoints(donor, {Operation::Replace, donorJoint, ReplaceRole::Donor});
    const Matrix4 T = donorTransform(receiver, receiverJoint, donor, donorJoint, placement);
    const Matrix4 Tinv = T.inverse();

    ResultSkeleton out;
    out.donorTransform = T;
    std::set<std::string> used;
    const int Jr = static_cast<int>(receiver.joints.size()), Jd = static_cast<int>(donor.joints.size());
    std::vector<int> fromReceiver(Jr, -1), fromDonor(Jd, -1);
    for (int j = 0; j < Jr; ++j) {
        if (!kr[j] && j != receiverJoint) continue;
        const int r = static_cast<int>(out.joints.size());
        fromReceiver[j] = r;
        Joint joint = receiver.joints[j];
        joint.name = uniqueName(joint.name, used);
        if (j == receiverJoint) {
            out.mergedJoint = r;
            fromDonor[donorJoint] = r;
            joint.globalRest = averageRestPose(receiver.joints[j].globalRest, T * donor.joints[donorJoint].globalRest);
            joint.inverseBind = joint.globalRest.inverse();
        }
        out.joints.push_back(joint);
        out.mapping[0].push_back(j);
        out.mapping[1].push_back(j == receiverJoint ? donorJoint : -1);
    }
    for (int j = 0; j < Jd; ++j) {
        if (!kd[j] || j == donorJoint) continue;
        fromDonor[j] = static_cast<int>(out.joints.size());
        Joint joint = donor.joints[j];
        joint.name = uniqueName(joint.name, used);
        joint.globalRest = T * joint.globalRest;
        joint.inverseBind = joint.inverseBind * Tinv;
        out.joints.push_back(joint);
        out.mapping[0].push_back(-1);
        out.mapping[1].push_back(j);
    }
    // Parents: receiver joints keep theirs (all surviving: k is closed under ancestors);
    // donor joints point to the remapped donor parent, the merged joint for donorJoint's children.
    for (std::size_t r = 0; r < out.joints.size(); ++r) {
        Joint& joint = out.joints[r];
        if (out.mapping[0][r] >= 0) joint.parent = joint.parent >= 0 ? fromReceiver[joint.parent] : -1;
        else joint.parent = joint.parent >= 0 ? fromDonor[joint.parent] : -1;
    }
    localFromGlobal(out.joints);
    return out;
}

namespace {

Eigen::Vector3d position(const Joint& j, const Matrix4& T) { return (T * j.globalRest).topRightCorner<3, 1>(); }

/// d_p (unit bone direction from the parent) and d_c (mean unit direction to the children)
/// of eq. 4.11; zero vectors when missing.
void boneDirections(const std::vector<Joint>& joints, const std::vector<std::vector<int>>& children, const Matrix4& T,
                    std::vector<Eigen::Vector3d>& dp, std::vector<Eigen::Vector3d>& dc)
{
    const std::size_t n = joints.size();
    dp.assign(n, Eigen::Vector3d::Zero());
    dc.assign(n, Eigen::Vector3d::Zero());
    for (std::size_t j = 0; j < n; ++j) {
        const Eigen::Vector3d p = position(joints[j], T);
        if (joints[j].parent >= 0) {
            const Eigen::Vector3d d = p - position(joints[joints[j].parent], T);
            if (d.norm() > 0) dp[j] = d.normalized();
        }
        Eigen::Vector3d sum = Eigen::Vector3d::Zero();
        for (int c : children[j]) {
            const Eigen::Vector3d d = position(joints[c], T) - p;
            if (d.norm() > 0) sum += d.normalized();
        }
        if (!children[j].empty()) dc[j] = sum / double(children[j].size());
    }
}

} // namespace

std::vector<int> completeJointMapping(const std::vector<Joint>& result, std::vector<int> gamma,
                                      const std::vector<Joint>& input, const Matrix4& inputTransform,
                                      const JointMatchingParams& params)
{
    const int J = static_cast<int>(result.size()), Q = static_cast<int>(input.size());
    if (static_cast<int>(gamma.size()) != J)
        throw core::UsageError("joint mapping has " + std::to_string(gamma.size()) + " entries for " +
                               std::to_string(J) + " result joints");
    if (Q == 0) throw core::UsageError("joint mapping onto an empty skeleton");
    for (int g : gamma)
        if (g < -1 || g >= Q) throw core::UsageError("joint mapping entry " + std::to_string(g) + " is out of range");
    const auto cr = jointChildren(result), ci = jointChildren(input);
    std::vector<Eigen::Vector3d> dpr, dcr, dpi, dci;
    boneDirections(result, cr, Matrix4::Identity(), dpr, dcr);
    boneDirections(input, ci, inputTransform, dpi, dci);
    std::vector<std::uint8_t> matched(Q, 0);
    for (int g : gamma)
        if (g >= 0) matched[g] = 1;
    auto f = [&](int a, int b) { return a >= 0 && b >= 0 && gamma[a] == b ? 1.0 : 0.0; };
    for (;;) {
        double best = -std::numeric_limits<double>::infinity();
        int bj = -1, bq = -1;
        for (int j = 0; j < J; ++j) {
            if (gamma[j] >= 0) continue;
            for (int q = 0; q < Q; ++q) {
                // Eq. 4.10.
                double children = 0.0;
                if (!cr[j].empty() && !ci[q].empty()) {
                    for (int a : cr[j])
                        for (int b : ci[q]) children += f(a, b);
                    children /= double(cr[j].size() * ci[q].size());
                }
                const double T = 0.5 * f(result[j].parent, input[q].parent) + 0.5 * children;
                const double G = 0.5 * dpr[j].dot(dpi[q]) + 0.5 * dcr[j].dot(dci[q]);  // eq. 4.11
                const double M = matched[q] ? 0.0 : 1.0;                                // eq. 4.12
                const double score = params.topology * T + params.geometry * G + params.unmatched * M;  // eq. 4.9
                if (score > best) {
                    best = score;
                    bj = j;
                    bq = q;
                }
            }
        }
        if (bj < 0) break;
        gamma[bj] = bq;
        matched[bq] = 1;
    }
    return gamma;
}

} // namespace fresa::composer
