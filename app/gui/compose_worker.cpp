// SPDX-License-Identifier: GPL-3.0-or-later
#include "gui/compose_worker.hpp"

#include "fresa/core/error.hpp"

#include <Eigen/Geometry>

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

bool operableJoint(const composer::Character& character, int joint)
{
    if (joint < 0 || static_cast<std::size_t>(joint) >= character.joints.size()) return false;
    if (character.joints[static_cast<std::size_t>(joint)].parent < 0) return false;
    for (const composer::Joint& j : character.joints)
        if (j.parent == joint) return true;
    return false;
}

} // namespace fresa::app
