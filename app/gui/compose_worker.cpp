// SPDX-License-Identifier: GPL-3.0-or-later
#include "gui/compose_worker.hpp"

#include "fresa/core/error.hpp"

#include <Eigen/Geometry>
#include <Eigen/SVD>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <numbers>

namespace fresa::app {
namespace {

double secondsSince(std::chrono::steady_clock::time_point start)
{
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

} // namespace

// Every destructor: jobs_ cancels the current request and joins the threads, which only post events.

CharacterLoadWorker::CharacterLoadWorker(QObject* parent) : QObject(parent) {}
CharacterLoadWorker::~CharacterLoadWorker() = default;

std::shared_ptr<QtProgress> CharacterLoadWorker::run(const QString& path)
{
    return jobs_.start([this, path](QtProgress& progress, std::uint64_t generation) {
        auto outcome = std::make_shared<CharacterLoadOutcome>();
        outcome->path = path;
        const auto start = std::chrono::steady_clock::now();
        const JobEnd end = runGuarded(
            [&] {
                outcome->character = std::make_shared<const composer::Character>(
                    composer::loadCharacter(path.toStdString(), {}, &outcome->report, &progress));
            },
            QStringLiteral("not enough memory to load this character"), QStringLiteral("loading failed: "));
        outcome->seconds = secondsSince(start);
        postJobEnd(this, jobs_, generation, outcome, end);
    });
}

SelectionWorker::SelectionWorker(QObject* parent) : QObject(parent) {}
SelectionWorker::~SelectionWorker() = default;

std::shared_ptr<QtProgress> SelectionWorker::run(std::vector<SelectionRequest> requests,
                                                 const composer::SelectionParams& params, std::uint64_t requestId)
{
    return jobs_.start([this, requests = std::move(requests), params, requestId](QtProgress& progress,
                                                                                std::uint64_t generation) {
        auto outcome = std::make_shared<SelectionOutcome>();
        outcome->hardness = params.hardness;
        outcome->requestId = requestId;
        const JobEnd end = runGuarded(
            [&] {
                for (const SelectionRequest& r : requests) {
                    outcome->figures.push_back(r.figure);
                    outcome->selections.push_back(
                        composer::computeSelection(*r.character, r.operation, params, progress));
                }
            },
            QStringLiteral("not enough memory for the select values"), QStringLiteral("preview failed: "));
        postJobEnd(this, jobs_, generation, outcome, end);
    });
}

ComposeWorker::ComposeWorker(QObject* parent) : QObject(parent) {}
ComposeWorker::~ComposeWorker() = default;

std::shared_ptr<QtProgress> ComposeWorker::run(std::vector<std::shared_ptr<const composer::Character>> inputs,
                                               std::vector<composer::ComposeOperation> operations,
                                               const composer::ComposeParams& params)
{
    return jobs_.start([this, inputs = std::move(inputs), operations = std::move(operations),
                        params](QtProgress& progress, std::uint64_t generation) {
        auto outcome = std::make_shared<ComposeOutcome>();
        outcome->inputs = inputs;
        outcome->operations = operations;
        const auto start = std::chrono::steady_clock::now();
        const JobEnd end = runGuarded(
            [&] {
                std::vector<composer::Character> copies;
                copies.reserve(inputs.size());
                for (const auto& c : inputs) copies.push_back(*c);
                outcome->result = std::make_shared<const composer::ComposeResult>(
                    composer::compose(std::move(copies), operations, params, progress));
            },
            QStringLiteral("not enough memory to compose; try a larger voxel size or fewer operations"),
            QStringLiteral("composing failed: "));
        outcome->seconds = secondsSince(start);
        postJobEnd(this, jobs_, generation, outcome, end);
    });
}

FabricationWorker::FabricationWorker(QObject* parent) : QObject(parent) {}
FabricationWorker::~FabricationWorker() = default;

std::shared_ptr<QtProgress> FabricationWorker::run(std::shared_ptr<const composer::ComposeResult> result,
                                                   const composer::FabricationParams& params)
{
    return jobs_.start([this, result = std::move(result), params](QtProgress& progress, std::uint64_t generation) {
        auto outcome = std::make_shared<FabricationOutcome>();
        outcome->source = result;
        const auto start = std::chrono::steady_clock::now();
        const JobEnd end = runGuarded(
            [&] {
                outcome->mesh = std::make_shared<const core::Mesh>(
                    composer::fabricationMesh(result->character.mesh, params, progress, &outcome->report));
            },
            QStringLiteral("not enough memory for the fabrication mesh; try a larger fabrication voxel size"),
            QStringLiteral("fabrication mesh failed: "));
        outcome->seconds = secondsSince(start);
        postJobEnd(this, jobs_, generation, outcome, end);
    });
}

core::Vec3 jointAxis(const composer::Character& character, int joint, int which)
{
    const composer::Matrix4& g = character.joints.at(static_cast<std::size_t>(joint)).globalRest;
    const core::Vec3 axis = g.block<3, 1>(0, std::clamp(which, 0, 2));
    const double n = axis.norm();
    return n > 1e-12 && std::isfinite(n) ? core::Vec3(axis / n) : core::Vec3::UnitX();
}

std::vector<core::Vec3> poseLinearBlend(const composer::Character& character, int joint, const core::Vec3& axis,
                                        double degrees)
{
    const std::size_t joints = character.joints.size();
    // The subtree of `joint`: a joint is in it when its parent chain reaches `joint`.
    std::vector<std::int8_t> inSubtree(joints, -1);
    const auto subtree = [&](auto&& self, int k) -> bool {
        if (k < 0) return false;
        auto& memo = inSubtree[static_cast<std::size_t>(k)];
        if (memo < 0) memo = (k == joint || self(self, character.joints[static_cast<std::size_t>(k)].parent)) ? 1 : 0;
        return memo == 1;
    };
    const Eigen::Vector3d pivot = character.joints.at(static_cast<std::size_t>(joint)).globalRest.block<3, 1>(0, 3);
    Eigen::Affine3d turn = Eigen::Translation3d(pivot) *
                           Eigen::AngleAxisd(degrees * std::numbers::pi / 180.0, axis.normalized()) *
                           Eigen::Translation3d(-pivot);
    std::vector<composer::Matrix4> skin(joints);
    for (std::size_t k = 0; k < joints; ++k) {
        const composer::Joint& j = character.joints[k];
        const composer::Matrix4 posed = subtree(subtree, static_cast<int>(k)) ? composer::Matrix4(turn.matrix() * j.globalRest)
                                                                              : j.globalRest;
        skin[k] = posed * j.inverseBind;
    }
    const core::Mesh& mesh = character.mesh;
    std::vector<core::Vec3> out(mesh.vertexCount());
    for (std::size_t v = 0; v < mesh.vertexCount(); ++v) {
        const core::Vec3 p = mesh.vertices[v];
        const auto influences = character.weights.influences(v);
        if (influences.empty()) {
            out[v] = p;
            continue;
        }
        Eigen::Vector4d sum = Eigen::Vector4d::Zero();
        for (const composer::Influence& i : influences) sum += i.weight * (skin[i.joint] * p.homogeneous());
        out[v] = sum.head<3>();
    }
    return out;
}

namespace {

/// inSubtree[k]: joint k lies in `root`'s subtree (root included). Cycle-safe.
std::vector<char> subtreeMask(const std::vector<composer::Joint>& joints, int root)
{
    std::vector<char> mask(joints.size(), 0);
    for (std::size_t j = 0; j < joints.size(); ++j) {
        int k = static_cast<int>(j);
        for (std::size_t steps = 0; k >= 0 && steps <= joints.size(); ++steps) {
            if (k == root) {
                mask[j] = 1;
                break;
            }
            k = joints[static_cast<std::size_t>(k)].parent;
        }
    }
    return mask;
}

} // namespace

std::vector<core::Vec3> posedJointPositions(const composer::Character& character, int joint, const core::Vec3& axis,
                                            double degrees)
{
    const std::vector<char> moved = subtreeMask(character.joints, joint);
    const Eigen::Vector3d pivot = character.joints.at(static_cast<std::size_t>(joint)).globalRest.block<3, 1>(0, 3);
    const Eigen::Affine3d turn = Eigen::Translation3d(pivot) *
                                 Eigen::AngleAxisd(degrees * std::numbers::pi / 180.0, axis.normalized()) *
                                 Eigen::Translation3d(-pivot);
    std::vector<core::Vec3> out;
    out.reserve(character.joints.size());
    for (std::size_t k = 0; k < character.joints.size(); ++k) {
        const composer::Matrix4& g = character.joints[k].globalRest;
        const composer::Matrix4 posed = moved[k] ? composer::Matrix4(turn.matrix() * g) : g;
        out.emplace_back(posed.block<3, 1>(0, 3));
    }
    return out;
}

composer::DonorPlacement placementFromTransform(const composer::Matrix4& transform, const composer::Matrix4& receiverRest,
                                                const composer::Matrix4& donorRest)
{
    if (!transform.allFinite() || !receiverRest.allFinite() || !donorRest.allFinite() ||
        std::abs(donorRest.topLeftCorner<3, 3>().determinant()) < 1e-300 ||
        std::abs(receiverRest.topLeftCorner<3, 3>().determinant()) < 1e-300)
        throw core::UsageError("replace placement: the transform or a joint's rest pose is singular or not finite");
    const composer::Matrix4 q = transform * donorRest * receiverRest.inverse();
    const Eigen::Matrix3d linear = q.topLeftCorner<3, 3>();
    const double det = linear.determinant();
    if (!(det > 0.0)) throw core::UsageError("replace placement: the transform mirrors or collapses the part");
    composer::DonorPlacement out;
    out.scale = std::cbrt(det);
    // Nearest rotation (polar factor) of linear / s.
    const Eigen::JacobiSVD<Eigen::Matrix3d> svd(linear / out.scale, Eigen::ComputeFullU | Eigen::ComputeFullV);
    const Eigen::Matrix3d rotation = svd.matrixU() * svd.matrixV().transpose();
    // R = Rz(c) * Ry(b) * Rx(a): Eigen's eulerAngles(2, 1, 0) gives (c, b, a), b in [0, pi]
    // there; written with the middle angle in [-90, 90] instead, which is the unique
    // choice away from gimbal lock and keeps small angles small.
    const double b = std::asin(std::clamp(-rotation(2, 0), -1.0, 1.0));
    double a = 0.0, c = 0.0;
    if (std::abs(rotation(2, 0)) < 1.0 - 1e-12) {
        a = std::atan2(rotation(2, 1), rotation(2, 2));
        c = std::atan2(rotation(1, 0), rotation(0, 0));
    } else {  // gimbal lock: only a - c (or a + c) is defined; put it all in a
        a = std::atan2(-rotation(1, 2), rotation(1, 1));
        c = 0.0;
    }
    out.rotationDegrees = Eigen::Vector3d(a, b, c) * (180.0 / std::numbers::pi);
    const Eigen::Vector3d p = receiverRest.topRightCorner<3, 1>();
    out.translation = Eigen::Vector3d(q.topRightCorner<3, 1>()) + linear * p - p;
    return out;
}

core::Mesh detachedPart(const composer::Character& character, int joint, const std::vector<double>& select,
                        std::vector<core::Vec3>* joints, std::vector<int>* parents)
{
    const std::vector<char> subtree = subtreeMask(character.joints, joint);
    const core::Mesh& mesh = character.mesh;
    const std::size_t n = mesh.vertexCount();
    std::vector<char> inPart(n, 0);
    for (std::size_t v = 0; v < n; ++v) {
        if (select.size() == n) {
            inPart[v] = select[v] >= 0.5;
            continue;
        }
        double w = 0.0;
        for (const composer::Influence& i : character.weights.influences(v))
            if (i.joint < subtree.size() && subtree[i.joint]) w += i.weight;
        inPart[v] = w >= 0.5;
    }
    core::Mesh part;
    part.units = mesh.units;
    std::vector<core::Index> renumber(n, static_cast<core::Index>(-1));
    std::vector<core::Index> face;
    for (std::size_t f = 0; f < mesh.faceCount(); ++f) {
        const auto corners = mesh.face(f);
        if (!std::all_of(corners.begin(), corners.end(), [&](core::Index v) { return inPart[v] != 0; })) continue;
        face.clear();
        for (const core::Index v : corners) {
            if (renumber[v] == static_cast<core::Index>(-1)) renumber[v] = static_cast<core::Index>(part.addVertex(mesh.vertices[v]));
            face.push_back(renumber[v]);
        }
        part.addFace(face);
    }
    if (joints != nullptr || parents != nullptr) {
        std::vector<int> index(character.joints.size(), -1);
        std::vector<core::Vec3> p;
        std::vector<int> up;
        for (std::size_t k = 0; k < character.joints.size(); ++k)
            if (subtree[k]) {
                index[k] = static_cast<int>(p.size());
                p.emplace_back(character.joints[k].globalRest.block<3, 1>(0, 3));
            }
        for (std::size_t k = 0; k < character.joints.size(); ++k)
            if (subtree[k]) {
                const int parent = character.joints[k].parent;
                up.push_back(static_cast<int>(k) == joint || parent < 0 ? -1 : index[static_cast<std::size_t>(parent)]);
            }
        if (joints) *joints = std::move(p);
        if (parents) *parents = std::move(up);
    }
    return part;
}

bool operableJoint(const composer::Character& character, int joint)
{
    if (joint < 0 || static_cast<std::size_t>(joint) >= character.joints.size()) return false;
    if (character.joints[static_cast<std::size_t>(joint)].parent < 0) return false;
    for (const composer::Joint& j : character.joints)
        if (j.parent == joint) return true;
    return false;
}

} // namespace fresa::app
