// Fresa — the Compose workspace's background work: loading characters, the select-value preview, the composition and the fabrication mesh, off the UI thread; plus linear blend skinning for posing.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// The same Job split as PlanWorker (background_jobs.hpp, ARCHITECTURE.md rule 5): each
// worker runs one request at a time on its own thread with a QtProgress, never touches a
// widget, hands its result over on the UI thread, and drops the result of a request that a
// newer request (or invalidate()) superseded. Exactly one of finished / failed / cancelled
// is emitted per request that is not superseded.
#pragma once

#include "fresa/composer/character.hpp"
#include "fresa/composer/character_io.hpp"
#include "fresa/composer/compose.hpp"
#include "fresa/composer/selection.hpp"
#include "fresa/core/mesh.hpp"
#include "gui/background_jobs.hpp"
#include "gui/progress_widget.hpp"

#include <QObject>
#include <QString>

#include <cstdint>
#include <memory>
#include <vector>

namespace fresa::app {

/// A character read by composer::loadCharacter, with its report.
struct CharacterLoadOutcome {
    std::shared_ptr<const composer::Character> character;
    composer::LoadReport report;
    QString path;
    double seconds = 0.0;
};

class CharacterLoadWorker final : public QObject {
    Q_OBJECT
public:
    explicit CharacterLoadWorker(QObject* parent = nullptr);
    ~CharacterLoadWorker() override;
    /// Loads `path` (any format loadCharacter reads); a load still running is cancelled.
    std::shared_ptr<QtProgress> run(const QString& path);
    void invalidate() { jobs_.invalidate(); }
    bool busy() const { return jobs_.busy(); }
Q_SIGNALS:
    void finished(std::shared_ptr<fresa::app::CharacterLoadOutcome> outcome);
    void failed(const QString& message);
    void cancelled();

private:
    BackgroundJobs jobs_;
};

/// One character's select values for one operation (selection.hpp).
struct SelectionRequest {
    std::shared_ptr<const composer::Character> character;
    int figure = 0;  ///< the caller's index of the character (comes back in the outcome)
    composer::JointOperation operation;
};

struct SelectionOutcome {
    /// Per request, in order: figure index and its selection.
    std::vector<int> figures;
    std::vector<composer::Selection> selections;
    double hardness = 0.0;
    std::uint64_t requestId = 0;  ///< the `requestId` given to run()
};

class SelectionWorker final : public QObject {
    Q_OBJECT
public:
    explicit SelectionWorker(QObject* parent = nullptr);
    ~SelectionWorker() override;
    /// composer::computeSelection for every request with `params` (its hardness in (-1, 1)).
    /// A preview still running is cancelled and its result dropped (the hardness slider
    /// sends one request per step; only the last one is shown).
    std::shared_ptr<QtProgress> run(std::vector<SelectionRequest> requests, const composer::SelectionParams& params,
                                    std::uint64_t requestId);
    void invalidate() { jobs_.invalidate(); }
    bool busy() const { return jobs_.busy(); }
Q_SIGNALS:
    void finished(std::shared_ptr<fresa::app::SelectionOutcome> outcome);
    void failed(const QString& message);
    void cancelled();

private:
    BackgroundJobs jobs_;
};

struct ComposeOutcome {
    std::shared_ptr<const composer::ComposeResult> result;
    /// The input characters as passed to compose() (only those the queue uses, in the
    /// order of the panel's list), and the operations with their indices into them.
    std::vector<std::shared_ptr<const composer::Character>> inputs;
    std::vector<composer::ComposeOperation> operations;
    double seconds = 0.0;
};

class ComposeWorker final : public QObject {
    Q_OBJECT
public:
    explicit ComposeWorker(QObject* parent = nullptr);
    ~ComposeWorker() override;
    /// composer::compose(inputs, operations, params) (the characters are copied on the
    /// worker thread; the shared pointers keep them alive). A run still going is cancelled.
    std::shared_ptr<QtProgress> run(std::vector<std::shared_ptr<const composer::Character>> inputs,
                                    std::vector<composer::ComposeOperation> operations,
                                    const composer::ComposeParams& params);
    void invalidate() { jobs_.invalidate(); }
    bool busy() const { return jobs_.busy(); }
Q_SIGNALS:
    void finished(std::shared_ptr<fresa::app::ComposeOutcome> outcome);
    void failed(const QString& message);
    void cancelled();

private:
    BackgroundJobs jobs_;
};

struct FabricationOutcome {
    std::shared_ptr<const core::Mesh> mesh;  ///< closed, manifold, rest pose, the result's unit
    composer::FabricationReport report;
    std::shared_ptr<const composer::ComposeResult> source;  ///< the result it was made from
    double seconds = 0.0;
};

class FabricationWorker final : public QObject {
    Q_OBJECT
public:
    explicit FabricationWorker(QObject* parent = nullptr);
    ~FabricationWorker() override;
    /// composer::fabricationMesh of `result`'s mesh with `params`.
    std::shared_ptr<QtProgress> run(std::shared_ptr<const composer::ComposeResult> result,
                                    const composer::FabricationParams& params);
    void invalidate() { jobs_.invalidate(); }
    bool busy() const { return jobs_.busy(); }
Q_SIGNALS:
    void finished(std::shared_ptr<fresa::app::FabricationOutcome> outcome);
    void failed(const QString& message);
    void cancelled();

private:
    BackgroundJobs jobs_;
};

/// Linear blend skinning of `character` with joint `joint` turned by `degrees` about the
/// unit `axis` (model frame) through the joint's rest position (globalRest's translation);
/// every other joint keeps its rest pose relative to its parent, so the joint's subtree
/// turns with it. Posed global G'_k = R * G_k for k in the subtree, G_k otherwise; skinning
/// matrix M_k = G'_k * inverseBind_k; v' = sum_k W(v, k) M_k v. Returns #V positions (the
/// character's unit). A vertex without weights stays where it is. Preconditions: joint in
/// range, axis non-zero (it is normalised).
std::vector<core::Vec3> poseLinearBlend(const composer::Character& character, int joint, const core::Vec3& axis,
                                        double degrees);

/// The rotation axis of the posing: joint `joint`'s local axis `which` (0 X, 1 Y, 2 Z) in
/// the model frame (a column of globalRest, normalised); +X when that column is degenerate.
core::Vec3 jointAxis(const composer::Character& character, int joint, int which);

/// Whether joint `joint` of `character` may take an operation: neither a root nor a leaf
/// (selection.hpp).
bool operableJoint(const composer::Character& character, int joint);

/// The joint positions of the pose poseLinearBlend draws (the character's unit): the
/// translation of every posed global G'_k (R * G_k in `joint`'s subtree, G_k elsewhere), so
/// each bone keeps its rest length and the skeleton matches the skinned surface (a vertex
/// bound wholly to joint k at G_k's origin goes where G'_k takes it when inverseBind_k =
/// G_k^-1). Preconditions as poseLinearBlend.
std::vector<core::Vec3> posedJointPositions(const composer::Character& character, int joint, const core::Vec3& axis,
                                            double degrees);

/// The user's placement of a replace's donor that composer::donorTransform turns into
/// `transform`: with A = receiverRest, B = donorRest, Q = transform * B * A^-1 is
/// Tr(t) Tr(p) R s Tr(-p) (p = A's translation); s = cbrt(det Q_3x3) (uniform), R the
/// nearest rotation to Q_3x3 / s, its angles in degrees for R = Rz * Ry * Rx (each in
/// (-180, 180]), t = Q p - p. Exact (up to rounding) for any transform donorTransform
/// makes; a non-uniform or mirroring linear part is projected onto the nearest similarity.
/// Throws core::UsageError when transform or the rest poses are not finite, B is singular,
/// or Q's linear part is not orientation preserving.
composer::DonorPlacement placementFromTransform(const composer::Matrix4& transform, const composer::Matrix4& receiverRest,
                                                const composer::Matrix4& donorRest);

/// The part a detach of `joint` keeps of `character`, for the replace placement preview:
/// the faces all of whose vertices are in the part, with the used vertices renumbered
/// (donor frame, the character's unit). A vertex is in the part when select[v] >= 0.5 if
/// `select` has one value per vertex (the donor side's select values, seed 4.2.2), else when
/// its weights on `joint`'s subtree sum to >= 0.5. `joints` / `parents` receive the subtree's
/// joint positions and parents (indices into `joints`, -1 for the part's root = `joint`).
/// Precondition: joint in range.
core::Mesh detachedPart(const composer::Character& character, int joint, const std::vector<double>& select,
                        std::vector<core::Vec3>* joints = nullptr, std::vector<int>* parents = nullptr);

} // namespace fresa::app
