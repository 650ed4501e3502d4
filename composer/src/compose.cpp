// Fresa — the SkinMixer queue: placement, per-operation pipelines, joining, and the fabrication re-mesh (seed 4.2, 4.2.7).
// SPDX-License-Identifier: GPL-3.0-or-later
#include "fresa/composer/compose.hpp"

#include "fresa/core/error.hpp"

#include <algorithm>
#include <array>
#include <cctype>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <deque>
#include <map>
#include <numeric>
#include <set>

namespace fresa::composer {

namespace {

using Clock = std::chrono::steady_clock;
double secondsSince(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

std::uint64_t peakResidentBytes()
{
    std::uint64_t kb = 0;
    if (std::FILE* f = std::fopen("/proc/self/status", "r")) {
        char line[256];
        while (std::fgets(line, sizeof line, f)) {
            unsigned long long v = 0;
            if (std::sscanf(line, "VmHWM: %llu kB", &v) == 1) {
                kb = v;
                break;
            }
        }
        std::fclose(f);
    }
    return kb * 1024;
}

std::string lower(std::string s)
{
    for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    return s;
}

std::size_t editDistance(const std::string& a, const std::string& b)
{
    std::vector<std::size_t> prev(b.size() + 1), cur(b.size() + 1);
    std::iota(prev.begin(), prev.end(), std::size_t{0});
    for (std::size_t i = 1; i <= a.size(); ++i) {
        cur[0] = i;
        for (std::size_t j = 1; j <= b.size(); ++j)
            cur[j] = std::min({prev[j] + 1, cur[j - 1] + 1, prev[j - 1] + (a[i - 1] == b[j - 1] ? 0 : 1)});
        std::swap(prev, cur);
    }
    return prev[b.size()];
}

/// "#12" (a helper: GCC 12 warns -Wrestrict on hashIndex(j) when inlined).
std::string hashIndex(int j)
{
    std::string s = std::to_string(j);
    s.insert(s.begin(), '#');
    return s;
}

/// Root / leaf / range check with a message naming the operation.
void checkOperationJoint(const Character& c, int j, const std::string& what)
{
    const int J = static_cast<int>(c.joints.size());
    if (j < 0 || j >= J)
        throw core::UsageError(what + ": joint index " + std::to_string(j) + " is out of range for '" + c.name +
                               "' (" + std::to_string(J) + " joints)");
    const Joint& joint = c.joints[std::size_t(j)];
    if (joint.parent < 0)
        throw core::UsageError(what + ": joint '" + joint.name + "' of '" + c.name +
                               "' is a root; remove, detach and replace need a joint with a parent and children "
                               "(seed 4.1)");
    bool hasChild = false;
    for (const auto& o : c.joints) hasChild = hasChild || o.parent == j;
    if (!hasChild)
        throw core::UsageError(what + ": joint '" + joint.name + "' of '" + c.name +
                               "' is a leaf; remove, detach and replace need a joint with a parent and children "
                               "(seed 4.1)");
}

double hardnessOf(const std::optional<double>& h, double fallback, const std::string& what)
{
    const double v = h ? *h : fallback;
    if (!(v > -1.0 && v < 1.0))
        throw core::UsageError(what + ": hardness " + core::formatNumber(v) + " is outside (-1, 1) (eq. 4.2)");
    return v;
}

/// The sorted, merged, capped and normalised row (step 5 of the file comment).
/// Returns true when the values were changed (cap or normalisation).
bool finishRow(std::vector<Influence>& row, int maxInfluences)
{
    std::sort(row.begin(), row.end(), [](const Influence& a, const Influence& b) { return a.joint < b.joint; });
    std::vector<Influence> merged;
    bool changed = false;
    for (const auto& e : row) {
        if (!merged.empty() && merged.back().joint == e.joint) {
            merged.back().weight += e.weight;
            changed = true;
        } else {
            merged.push_back(e);
        }
    }
    std::erase_if(merged, [](const Influence& e) { return !(e.weight > 0.0); });
    std::sort(merged.begin(), merged.end(), [](const Influence& a, const Influence& b) {
        return a.weight != b.weight ? a.weight > b.weight : a.joint < b.joint;
    });
    if (maxInfluences > 0 && merged.size() > std::size_t(maxInfluences)) {
        merged.resize(std::size_t(maxInfluences));
        changed = true;
    }
    double sum = 0.0;
    for (const auto& e : merged) sum += e.weight;
    if (sum > 0.0 && std::abs(sum - 1.0) > 1e-12) {
        for (auto& e : merged) e.weight /= sum;
        changed = true;
    }
    row = std::move(merged);
    return changed;
}

/// Per input joint: the final joint that receives its weight (step 5), -1 when dropped.
std::vector<int> weightRedirect(const Character& input, const std::vector<int>& finalJoint)
{
    const int J = static_cast<int>(input.joints.size());
    const auto children = jointChildren(input.joints);
    std::vector<int> out(std::size_t(J), -1);
    for (int q = 0; q < J; ++q) {
        if (finalJoint[std::size_t(q)] >= 0) {
            out[std::size_t(q)] = finalJoint[std::size_t(q)];
            continue;
        }
        int a = input.joints[std::size_t(q)].parent;
        while (a >= 0 && finalJoint[std::size_t(a)] < 0) a = input.joints[std::size_t(a)].parent;
        if (a >= 0) {
            out[std::size_t(q)] = finalJoint[std::size_t(a)];
            continue;
        }
        std::vector<char> seen(std::size_t(J), 0);
        std::deque<int> queue{q};
        seen[std::size_t(q)] = 1;
        while (!queue.empty()) {
            const int x = queue.front();
            queue.pop_front();
            if (finalJoint[std::size_t(x)] >= 0) {
                out[std::size_t(q)] = finalJoint[std::size_t(x)];
                break;
            }
            std::vector<int> next;
            if (input.joints[std::size_t(x)].parent >= 0) next.push_back(input.joints[std::size_t(x)].parent);
            for (int c : children[std::size_t(x)]) next.push_back(c);
            for (int n : next)
                if (!seen[std::size_t(n)]) {
                    seen[std::size_t(n)] = 1;
                    queue.push_back(n);
                }
        }
    }
    return out;
}

/// Border and non-manifold edge counts, and vertex-connected components, of a mesh.
struct Topology {
    std::size_t border = 0, nonManifold = 0, components = 0;
    std::vector<std::uint32_t> vertexComponent;
};
Topology topology(const core::Mesh& m)
{
    Topology t;
    std::map<std::pair<core::Index, core::Index>, int> uses;
    std::vector<std::uint32_t> parent(m.vertexCount());
    std::iota(parent.begin(), parent.end(), 0u);
    auto find = [&](std::uint32_t x) {
        while (parent[x] != x) x = parent[x] = parent[parent[x]];
        return x;
    };
    for (std::size_t f = 0; f < m.faceCount(); ++f) {
        const auto idx = m.face(f);
        for (std::size_t k = 0; k < idx.size(); ++k) {
            const core::Index a = idx[k], b = idx[(k + 1) % idx.size()];
            ++uses[{std::min(a, b), std::max(a, b)}];
            const auto ra = find(a), rb = find(b);
            if (ra != rb) parent[std::max(ra, rb)] = std::min(ra, rb);
        }
    }
    for (const auto& [e, n] : uses) {
        t.border += n == 1;
        t.nonManifold += n > 2;
    }
    std::vector<char> used(m.vertexCount(), 0);
    for (core::Index v : m.faceIndices) used[v] = 1;
    std::map<std::uint32_t, std::uint32_t> ids;
    t.vertexComponent.assign(m.vertexCount(), 0);
    for (std::uint32_t v = 0; v < m.vertexCount(); ++v) {
        if (!used[v]) continue;
        const auto r = find(v);
        const auto it = ids.emplace(r, static_cast<std::uint32_t>(ids.size())).first;
        t.vertexComponent[v] = it->second;
    }
    t.components = ids.size();
    return t;
}

/// Placement order (base first, donors breadth first in queue order) and the base; checks
/// that the inputs form one tree through the Replaces.
std::vector<int> placementOrder(const std::vector<Character>& inputs, const std::vector<ComposeOperation>& ops,
                                int& base)
{
    const int n = static_cast<int>(inputs.size());
    std::vector<int> donorOf(inputs.size(), -1);  // input -> the Replace that takes it as donor
    std::vector<char> used(inputs.size(), 0);
    for (std::size_t k = 0; k < ops.size(); ++k) {
        const auto& op = ops[k];
        used[std::size_t(op.input)] = 1;
        if (op.operation != Operation::Replace) continue;
        used[std::size_t(op.donorInput)] = 1;
        if (donorOf[std::size_t(op.donorInput)] >= 0)
            throw core::UsageError("input '" + inputs[std::size_t(op.donorInput)].name +
                                   "' is the donor of two replace operations (" +
                                   std::to_string(donorOf[std::size_t(op.donorInput)] + 1) + " and " +
                                   std::to_string(k + 1) + "); a part can be attached at one place only");
        donorOf[std::size_t(op.donorInput)] = static_cast<int>(k);
    }
    for (int i = 0; i < n; ++i)
        if (!used[std::size_t(i)])
            throw core::UsageError("input " + std::to_string(i) + " ('" + inputs[std::size_t(i)].name +
                                   "') takes part in no operation; drop it or connect it with a replace");
    std::vector<int> bases;
    for (int i = 0; i < n; ++i)
        if (donorOf[std::size_t(i)] < 0) bases.push_back(i);
    if (bases.size() != 1) {
        std::string names;
        for (int b : bases) names += (names.empty() ? "'" : ", '") + inputs[std::size_t(b)].name + "'";
        throw core::UsageError(bases.empty() ? std::string("the replace operations form a cycle: every input is a donor")
                                             : "the inputs " + names +
                                                   " are not connected by replace operations; the result must be one "
                                                   "character (one skeleton tree)");
    }
    base = bases.front();
    std::vector<int> order{base};
    std::vector<char> placed(inputs.size(), 0);
    placed[std::size_t(base)] = 1;
    for (std::size_t head = 0; head < order.size(); ++head) {
        for (const auto& op : ops) {
            if (op.operation != Operation::Replace || op.input != order[head] || placed[std::size_t(op.donorInput)])
                continue;
            placed[std::size_t(op.donorInput)] = 1;
            order.push_back(op.donorInput);
        }
    }
    if (order.size() != std::size_t(n))
        throw core::UsageError("the replace operations form a cycle (a character is its own donor's donor)");
    return order;
}

} // namespace

std::string describeOperation(const ComposeOperation& op, const std::vector<Character>& inputs)
{
    auto name = [&](int i) {
        return i >= 0 && i < static_cast<int>(inputs.size()) ? inputs[std::size_t(i)].name : hashIndex(i);
    };
    auto joint = [&](int i, int j) {
        if (i < 0 || i >= static_cast<int>(inputs.size())) return hashIndex(j);
        const auto& c = inputs[std::size_t(i)];
        return j >= 0 && j < static_cast<int>(c.joints.size()) ? c.joints[std::size_t(j)].name : hashIndex(j);
    };
    std::string s = std::string(operationName(op.operation));
    for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    auto part = [&s](const std::string& text) {
        s += ':';
        s += text;
    };
    part(name(op.input));
    part(joint(op.input, op.joint));
    if (op.operation == Operation::Replace) {
        part(name(op.donorInput));
        part(joint(op.donorInput, op.donorJoint));
    }
    if (op.hardness) part(core::formatNumber(*op.hardness));
    return s;
}

std::vector<std::string> nearestJointNames(const Character& character, const std::string& name, std::size_t count)
{
    const std::string key = lower(name);
    std::vector<std::pair<std::size_t, std::size_t>> ranked;  // (distance, joint)
    for (std::size_t j = 0; j < character.joints.size(); ++j) {
        const std::string cand = lower(character.joints[j].name);
        std::size_t d = editDistance(key, cand);
        // A name that contains the query (or the reverse) ranks as close as its length difference.
        if (!key.empty() && (cand.find(key) != std::string::npos || key.find(cand) != std::string::npos))
            d = std::min(d, cand.size() > key.size() ? cand.size() - key.size() : key.size() - cand.size());
        ranked.emplace_back(d, j);
    }
    std::sort(ranked.begin(), ranked.end());
    std::vector<std::string> out;
    for (std::size_t k = 0; k < ranked.size() && k < count; ++k) out.push_back(character.joints[ranked[k].second].name);
    return out;
}

QueueSkeleton queueSkeleton(const std::vector<Character>& placedInputs, const std::vector<ComposeOperation>& ops,
                            const std::vector<int>& order)
{
    const std::size_t n = placedInputs.size();
    std::vector<char> inOrder(n, 0);
    for (int i : order) inOrder[std::size_t(i)] = 1;
    std::vector<std::vector<std::uint8_t>> alive(n);
    for (std::size_t i = 0; i < n; ++i) alive[i].assign(placedInputs[i].joints.size(), 1);
    // (receiver input, joint) -> (donor input, joint) of each Replace.
    std::map<std::pair<int, int>, std::pair<int, int>> merges;
    std::set<std::pair<int, int>> donorMerged;
    for (const auto& op : ops) {
        if (!inOrder[std::size_t(op.input)]) continue;
        const auto k = survivingJoints(placedInputs[std::size_t(op.input)],
                                       {op.operation, op.joint, ReplaceRole::Receiver});
        for (std::size_t j = 0; j < k.size(); ++j) alive[std::size_t(op.input)][j] &= k[j];
        if (op.operation != Operation::Replace || !inOrder[std::size_t(op.donorInput)]) continue;
        const auto kd = survivingJoints(placedInputs[std::size_t(op.donorInput)],
                                        {Operation::Replace, op.donorJoint, ReplaceRole::Donor});
        for (std::size_t j = 0; j < kd.size(); ++j) alive[std::size_t(op.donorInput)][j] &= kd[j];
        merges[{op.input, op.joint}] = {op.donorInput, op.donorJoint};
        donorMerged.insert({op.donorInput, op.donorJoint});
    }
    QueueSkeleton out;
    out.finalJoint.resize(n);
    for (std::size_t i = 0; i < n; ++i) out.finalJoint[i].assign(placedInputs[i].joints.size(), -1);
    std::set<std::string> used;
    auto unique = [&](const std::string& name) {
        std::string s = name;
        for (int k = 2; used.count(s); ++k) s = name + "_" + std::to_string(k);
        used.insert(s);
        return s;
    };
    for (int i : order) {
        const Character& c = placedInputs[std::size_t(i)];
        for (int j = 0; j < static_cast<int>(c.joints.size()); ++j) {
            if (donorMerged.count({i, j})) continue;  // lives on as its receiver's merged joint
            const auto merge = merges.find({i, j});
            if (!alive[std::size_t(i)][std::size_t(j)] && merge == merges.end()) continue;
            const int f = static_cast<int>(out.joints.size());
            Joint joint = c.joints[std::size_t(j)];
            joint.name = unique(joint.name);
            if (merge != merges.end()) {
                const auto [d, dj] = merge->second;
                joint.globalRest = averageRestPose(joint.globalRest,
                                                   placedInputs[std::size_t(d)].joints[std::size_t(dj)].globalRest);
                joint.inverseBind = joint.globalRest.inverse();
                out.finalJoint[std::size_t(d)][std::size_t(dj)] = f;
            }
            out.finalJoint[std::size_t(i)][std::size_t(j)] = f;
            out.joints.push_back(std::move(joint));
            out.jointInput.push_back(i);
            out.sourceJoint.push_back(j);
        }
    }
    for (std::size_t f = 0; f < out.joints.size(); ++f) {
        const int i = out.jointInput[f], j = out.sourceJoint[f];
        const int p = placedInputs[std::size_t(i)].joints[std::size_t(j)].parent;
        out.joints[f].parent = p >= 0 ? out.finalJoint[std::size_t(i)][std::size_t(p)] : -1;
    }
    for (auto& j : out.joints)
        j.localRest = j.parent < 0 ? j.globalRest
                                   : Matrix4(out.joints[std::size_t(j.parent)].globalRest.inverse() * j.globalRest);
    std::string roots;
    std::size_t rootCount = 0;
    for (const auto& j : out.joints)
        if (j.parent < 0) roots += (rootCount++ ? ", '" : "'") + j.name + "'";
    if (rootCount != 1)
        throw core::UsageError(rootCount == 0 ? std::string("the operations leave no joint")
                                              : "the operations leave " + std::to_string(rootCount) +
                                                    " separate skeletons (roots " + roots +
                                                    "); the result must be one tree: check for a detach above "
                                                    "another operation's joint or a replace on a removed joint");
    return out;
}

ComposeResult compose(std::vector<Character> inputs, const std::vector<ComposeOperation>& ops,
                      const ComposeParams& params, core::Progress& progress)
{
    const auto start = Clock::now();
    if (ops.empty()) throw core::UsageError("compose: no operation given");
    if (inputs.empty()) throw core::UsageError("compose: no input character given");
    selectionParamTable().validate(params.selection, "selection");
    blendFieldParamTable().validate(params.field, "blend field");
    stitchParamTable().validate(params.stitch, "stitching");
    weightTransferParamTable().validate(params.weights, "weight transfer");
    const int n = static_cast<int>(inputs.size());
    std::vector<std::string> labels(ops.size());
    for (std::size_t k = 0; k < ops.size(); ++k) {
        const auto& op = ops[k];
        const std::string what = "operation " + std::to_string(k + 1);
        if (op.input < 0 || op.input >= n)
            throw core::UsageError(what + ": input index " + std::to_string(op.input) + " is out of range (" +
                                   std::to_string(n) + " inputs)");
        labels[k] = what + " (" + describeOperation(op, inputs) + ")";
        checkOperationJoint(inputs[std::size_t(op.input)], op.joint, labels[k]);
        hardnessOf(op.hardness, params.selection.hardness, labels[k]);
        if (op.operation == Operation::Replace) {
            if (op.donorInput < 0 || op.donorInput >= n)
                throw core::UsageError(labels[k] + ": donor input index " + std::to_string(op.donorInput) +
                                       " is out of range (" + std::to_string(n) + " inputs)");
            if (op.donorInput == op.input)
                throw core::UsageError(labels[k] + ": receiver and donor are the same input");
            checkOperationJoint(inputs[std::size_t(op.donorInput)], op.donorJoint, labels[k]);
            hardnessOf(op.donorHardness ? op.donorHardness : op.hardness, params.selection.hardness, labels[k]);
        }
    }
    for (const auto& c : inputs) validateCharacter(c, c.name);

    ComposeResult result;
    auto& stats = result.statistics;
    auto& prov = result.provenance;

    // 1. Placement.
    int base = 0;
    const std::vector<int> order = placementOrder(inputs, ops, base);
    prov.baseInput = base;
    prov.placement.assign(std::size_t(n), Matrix4::Identity());
    for (std::size_t h = 1; h < order.size(); ++h) {
        const int d = order[h];
        for (const auto& op : ops) {
            if (op.operation != Operation::Replace || op.donorInput != d) continue;
            const Matrix4 T = donorTransform(inputs[std::size_t(op.input)], op.joint, inputs[std::size_t(d)],
                                             op.donorJoint, op.placement);
            inputs[std::size_t(d)] = transformCharacter(inputs[std::size_t(d)], T);
            prov.placement[std::size_t(d)] = T;  // the receiver is already placed: T maps the donor's own frame to the base's
        }
    }
    // The whole queue's skeleton (checks it is one tree before the expensive stages).
    const QueueSkeleton skeleton = queueSkeleton(inputs, ops, order);
    stats.joinSeconds += secondsSince(start);

    // 2. Per operation.
    struct OpRun {
        std::vector<int> inputs;  // slot -> input
        std::vector<std::vector<FaceClass>> faceClass;
        StitchedMesh stitched;
        WeightTransferResult weights;
        QueueSkeleton skeleton;
    };
    std::vector<OpRun> runs(ops.size());
    const double share = 0.95 / double(ops.size());
    for (std::size_t k = 0; k < ops.size(); ++k) {
        const auto& op = ops[k];
        OpRun& run = runs[k];
        OperationStatistics os;
        os.text = describeOperation(op, inputs);
        core::SubProgress sub(progress, share * double(k), share * double(k + 1));
        const std::string stage = "operation " + std::to_string(k + 1) + "/" + std::to_string(ops.size()) + ": ";
        const auto opStart = Clock::now();
        try {
            run.inputs.push_back(op.input);
            if (op.operation == Operation::Replace) run.inputs.push_back(op.donorInput);
            // Selection (seed 4.2.2–4.2.3).
            sub.report(0.0, stage + "select values");
            auto t = Clock::now();
            std::vector<BlendInput> blendInputs;
            for (std::size_t s = 0; s < run.inputs.size(); ++s) {
                SelectionParams sp = params.selection;
                sp.hardness = s == 0 ? hardnessOf(op.hardness, params.selection.hardness, labels[k])
                                     : hardnessOf(op.donorHardness ? op.donorHardness : op.hardness,
                                                  params.selection.hardness, labels[k]);
                const JointOperation jop{op.operation, s == 0 ? op.joint : op.donorJoint,
                                         s == 0 ? ReplaceRole::Receiver : ReplaceRole::Donor};
                core::NullProgress quiet;
                Selection sel = computeSelection(inputs[std::size_t(run.inputs[s])], jop, sp, quiet);
                sub.check();
                os.preservedFaces += sel.preservedFaces;
                os.blendedFaces += sel.blendedFaces;
                os.discardedFaces += sel.discardedFaces;
                run.faceClass.push_back(sel.faceClass);
                blendInputs.push_back({inputs[std::size_t(run.inputs[s])].mesh, std::move(sel.select),
                                       std::move(sel.faceClass)});
            }
            os.times.selection = secondsSince(t);
            // FE: fields (seed 4.2.3). A Remove or Detach with no blended face (every face
            // preserved or discarded, e.g. rigid components cut at a joint between two
            // separate meshes: BCN_Epileptic's head at B_Root_Neck_H) needs no field and has
            // no new surface: the preserved faces are the result of the operation as they are.
            sub.report(0.1, stage + "fields");
            t = Clock::now();
            std::optional<BlendField> field;
            std::vector<BlendInput> unblended;
            if (os.blendedFaces == 0 && op.operation != Operation::Replace) {
                unblended = std::move(blendInputs);
            } else {
                core::SubProgress fieldProgress(sub, 0.1, 0.6);
                field.emplace(std::move(blendInputs), op.operation, params.field, fieldProgress);
                os.field = field->statistics();
            }
            os.times.fields = secondsSince(t);
            // SB: isosurface, refinement, stitching (4.2.3–4.2.4).
            sub.report(0.6, stage + "surface");
            t = Clock::now();
            core::SubProgress surfaceProgress(sub, 0.6, 0.85);
            const BlendSurface surface = field ? extractBlendSurface(*field, surfaceProgress) : BlendSurface{};
            run.stitched = stitchBoundaries(field ? std::span<const BlendInput>(field->inputs())
                                                  : std::span<const BlendInput>(unblended),
                                            surface, params.stitch, surfaceProgress);
            os.times.surface = secondsSince(t);
            if (!field && run.stitched.statistics.preservedChains > 0)
                stats.warnings.push_back(labels[k] + ": no face is blended but " +
                                         std::to_string(run.stitched.statistics.preservedChains) +
                                         " preserved borders meet discarded faces; they stay open");
            os.stitch = run.stitched.statistics;
            // WB: weights (4.2.6) on this operation's own skeleton.
            sub.report(0.85, stage + "weights");
            t = Clock::now();
            run.skeleton = queueSkeleton(inputs, {op}, run.inputs);
            ResultSkeleton rs;
            rs.joints = run.skeleton.joints;
            std::vector<const Character*> opInputs;
            for (std::size_t s = 0; s < run.inputs.size(); ++s) {
                opInputs.push_back(&inputs[std::size_t(run.inputs[s])]);
                rs.mapping[s].assign(rs.joints.size(), -1);
            }
            for (std::size_t r = 0; r < rs.joints.size(); ++r) {
                const int s = run.skeleton.jointInput[r] == run.inputs[0] ? 0 : 1;
                rs.mapping[std::size_t(s)][r] = run.skeleton.sourceJoint[r];
            }
            if (op.operation == Operation::Replace) {
                rs.mergedJoint = run.skeleton.finalJoint[std::size_t(op.input)][std::size_t(op.joint)];
                rs.mapping[1][std::size_t(rs.mergedJoint)] = op.donorJoint;
            }
            const auto gamma = completeMappings(rs, opInputs, params.matching);
            std::vector<VertexSource> sources(run.stitched.mesh.vertexCount());
            for (std::size_t v = 0; v < sources.size(); ++v)
                sources[v] = run.stitched.vertexInput[v] >= 0
                                 ? VertexSource::preserved(run.stitched.vertexInput[v],
                                                           core::Index(run.stitched.sourceVertex[v]))
                                 : VertexSource::created();
            WeightTransferParams wp = params.weights;
            wp.threshold = params.field.threshold;
            core::SubProgress weightProgress(sub, 0.85, 1.0);
            run.weights = transferSkinWeights(rs, gamma, opInputs, run.stitched.mesh, sources, field ? &*field : nullptr, wp,
                                              weightProgress);
            os.times.weights = secondsSince(t);
            os.weights = run.weights.stats;
        } catch (const core::Cancelled&) {
            throw;
        } catch (const core::UsageError& e) {
            throw core::UsageError(labels[k] + ": " + e.what());
        } catch (const core::InputError& e) {
            throw core::InputError(labels[k] + ": " + e.what());
        }
        os.times.total = secondsSince(opStart);
        for (std::size_t v = 0; v < run.stitched.mesh.vertexCount(); ++v) os.newVertices += run.stitched.vertexInput[v] < 0;
        os.newTriangles = run.stitched.mesh.faceCount() - run.stitched.preservedFaces;
        if (os.stitch.unresolved > 0)
            stats.warnings.push_back(labels[k] + ": " + std::to_string(os.stitch.unresolved) +
                                     " border vertices of the new surface could not be stitched (open seams)");
        if (os.stitch.pairs < os.stitch.preservedChains)
            stats.warnings.push_back(labels[k] + ": " + std::to_string(os.stitch.preservedChains - os.stitch.pairs) +
                                     " of " + std::to_string(os.stitch.preservedChains) +
                                     " preserved borders were not stitched to the new surface (left open)");
        if (os.weights.filledBySpace > 0)
            stats.warnings.push_back(labels[k] + ": " + std::to_string(os.weights.filledBySpace) +
                                     " vertices took their weights from the nearest weighted vertex in space");
        stats.times.selection += os.times.selection;
        stats.times.fields += os.times.fields;
        stats.times.surface += os.times.surface;
        stats.times.weights += os.times.weights;
        stats.operations.push_back(std::move(os));
    }

    // 3. Joining.
    const auto joinStart = Clock::now();
    progress.report(0.95, "joining");
    std::vector<std::vector<char>> kept(inputs.size());
    for (int i = 0; i < n; ++i) kept[std::size_t(i)].assign(inputs[std::size_t(i)].mesh.faceCount(), 1);
    for (const auto& run : runs)
        for (std::size_t s = 0; s < run.inputs.size(); ++s) {
            auto& keep = kept[std::size_t(run.inputs[s])];
            for (std::size_t f = 0; f < keep.size(); ++f) keep[f] &= run.faceClass[s][f] == FaceClass::Preserved;
        }
    Character& out = result.character;
    out.name = inputs[std::size_t(base)].name + "_composed";
    out.mesh.units = inputs[std::size_t(base)].mesh.units;
    out.joints = skeleton.joints;
    prov.jointInput = skeleton.jointInput;
    prov.sourceJoint = skeleton.sourceJoint;
    std::vector<std::vector<std::int64_t>> finalVertex(inputs.size());
    auto addInputVertex = [&](int i, core::Index v) {
        const auto idx = out.mesh.addVertex(inputs[std::size_t(i)].mesh.vertices[v]);
        finalVertex[std::size_t(i)][v] = idx;
        prov.vertexInput.push_back(i);
        prov.sourceVertex.push_back(static_cast<std::int32_t>(v));
        prov.vertexOperation.push_back(-1);
        return idx;
    };
    for (int i : order) {
        const core::Mesh& m = inputs[std::size_t(i)].mesh;
        finalVertex[std::size_t(i)].assign(m.vertexCount(), -1);
        std::vector<char> usedV(m.vertexCount(), 0);
        for (std::size_t f = 0; f < m.faceCount(); ++f)
            if (kept[std::size_t(i)][f])
                for (core::Index v : m.face(f)) usedV[v] = 1;
        for (core::Index v = 0; v < m.vertexCount(); ++v)
            if (usedV[v]) addInputVertex(i, v);
    }
    stats.keptVertices = out.mesh.vertexCount();
    std::vector<core::Index> corners;
    for (int i : order) {
        const core::Mesh& m = inputs[std::size_t(i)].mesh;
        for (std::size_t f = 0; f < m.faceCount(); ++f) {
            if (!kept[std::size_t(i)][f]) continue;
            corners.clear();
            for (core::Index v : m.face(f)) corners.push_back(core::Index(finalVertex[std::size_t(i)][v]));
            out.mesh.addFace(corners);
            prov.faceInput.push_back(i);
            prov.sourceFace.push_back(static_cast<std::int32_t>(f));
        }
    }
    prov.keptFaces = stats.keptFaces = out.mesh.faceCount();
    // New surfaces, with the per-operation rows of their new vertices.
    std::vector<std::pair<std::size_t, std::size_t>> newRowOf;  // per new result vertex, in order: (operation, stitched vertex)
    std::vector<std::int64_t> newRowVertex;
    for (std::size_t k = 0; k < runs.size(); ++k) {
        const auto& st = runs[k].stitched;
        // Components of the new surface (triangles joined through shared vertices): one whose
        // seam vertices are all discarded by other operations lies in a part another operation
        // cut away (a remove inside a detached-away region) and is dropped.
        std::vector<std::uint32_t> root(st.mesh.vertexCount());
        std::iota(root.begin(), root.end(), 0u);
        auto find = [&](std::uint32_t x) {
            while (root[x] != x) x = root[x] = root[root[x]];
            return x;
        };
        for (std::size_t f = st.preservedFaces; f < st.mesh.faceCount(); ++f) {
            const auto idx = st.mesh.face(f);
            for (std::size_t c = 1; c < idx.size(); ++c) {
                const auto a = find(idx[0]), b = find(idx[c]);
                if (a != b) root[std::max(a, b)] = std::min(a, b);
            }
        }
        std::map<std::uint32_t, std::pair<std::size_t, std::size_t>> seam;  // root -> (kept, lost) seam corners
        for (std::size_t f = st.preservedFaces; f < st.mesh.faceCount(); ++f)
            for (core::Index v : st.mesh.face(f)) {
                if (st.vertexInput[v] < 0) continue;
                const int i = runs[k].inputs[std::size_t(st.vertexInput[v])];
                auto& [keptSeam, lostSeam] = seam[find(v)];
                (finalVertex[std::size_t(i)][std::size_t(st.sourceVertex[v])] >= 0 ? keptSeam : lostSeam) += 1;
            }
        auto dropped = [&](std::size_t f) {
            const auto it = seam.find(find(st.mesh.face(f)[0]));
            return it != seam.end() && it->second.first == 0 && it->second.second > 0;
        };
        std::vector<char> usedNew(st.mesh.vertexCount(), 0);
        std::size_t droppedHere = 0;
        for (std::size_t f = st.preservedFaces; f < st.mesh.faceCount(); ++f) {
            if (dropped(f)) {
                ++droppedHere;
                continue;
            }
            for (core::Index v : st.mesh.face(f)) usedNew[v] = st.vertexInput[v] < 0;
        }
        if (droppedHere > 0) {
            stats.droppedNewTriangles += droppedHere;
            stats.warnings.push_back(labels[k] + ": " + std::to_string(droppedHere) +
                                     " new triangles lie in a part another operation discards; dropped");
        }
        std::vector<std::int64_t> map(st.mesh.vertexCount(), -1);
        for (std::size_t v = 0; v < st.mesh.vertexCount(); ++v) {
            if (!usedNew[v]) continue;
            map[v] = out.mesh.addVertex(st.mesh.vertices[v]);
            prov.vertexInput.push_back(-1);
            prov.sourceVertex.push_back(-1);
            prov.vertexOperation.push_back(static_cast<std::int32_t>(k));
            newRowVertex.push_back(map[v]);
            newRowOf.emplace_back(k, v);
        }
        for (std::size_t f = st.preservedFaces; f < st.mesh.faceCount(); ++f) {
            if (dropped(f)) continue;
            corners.clear();
            for (core::Index v : st.mesh.face(f)) {
                if (map[v] < 0) {
                    const int i = runs[k].inputs[std::size_t(st.vertexInput[v])];
                    const auto sv = core::Index(st.sourceVertex[v]);
                    if (finalVertex[std::size_t(i)][sv] < 0) {
                        addInputVertex(i, sv);
                        ++stats.conflictVertices;
                    }
                    map[v] = finalVertex[std::size_t(i)][sv];
                }
                corners.push_back(core::Index(map[v]));
            }
            out.mesh.addFace(corners);
            prov.faceInput.push_back(-1);
            prov.sourceFace.push_back(-1);
        }
        stats.newTriangles += st.mesh.faceCount() - st.preservedFaces - droppedHere;
    }
    stats.newVertices = newRowVertex.size();
    if (stats.conflictVertices > 0)
        stats.warnings.push_back(std::to_string(stats.conflictVertices) +
                                 " border vertices of a new surface are discarded by another operation (operations "
                                 "too close together: seed 4.2.7); they are kept, but the seams may be open there");

    // 5. Weights.
    std::vector<std::vector<int>> redirect(inputs.size());
    for (int i = 0; i < n; ++i) redirect[std::size_t(i)] = weightRedirect(inputs[std::size_t(i)], skeleton.finalJoint[std::size_t(i)]);
    std::vector<int> target(out.joints.size());
    std::iota(target.begin(), target.end(), 0);
    if (params.weights.leafWeightsToParent) {
        const auto children = jointChildren(out.joints);
        for (std::size_t f = 0; f < out.joints.size(); ++f) {
            if (!children[f].empty() || out.joints[f].parent < 0) continue;
            const auto& src = inputs[std::size_t(skeleton.jointInput[f])];
            const int q = skeleton.sourceJoint[f];
            bool sourceHasChildren = false;
            for (const auto& j : src.joints) sourceHasChildren = sourceHasChildren || j.parent == q;
            if (sourceHasChildren) target[f] = out.joints[f].parent;
        }
    }
    std::vector<std::vector<Influence>> rows(out.mesh.vertexCount());
    std::vector<Influence> row;
    std::size_t newIndex = 0;
    for (std::size_t v = 0; v < out.mesh.vertexCount(); ++v) {
        row.clear();
        bool oneToOne = true;
        if (prov.vertexInput[v] >= 0) {
            const int i = prov.vertexInput[v];
            for (const auto& e : inputs[std::size_t(i)].weights.influences(std::size_t(prov.sourceVertex[v]))) {
                const int r = redirect[std::size_t(i)][e.joint];
                if (r < 0) {
                    oneToOne = false;
                    continue;
                }
                oneToOne = oneToOne && r == skeleton.finalJoint[std::size_t(i)][e.joint] && target[std::size_t(r)] == r;
                row.push_back({std::uint32_t(target[std::size_t(r)]), e.weight});
            }
        } else {
            const auto [k, sv] = newRowOf[newIndex++];
            const auto& rs = runs[k].skeleton;
            for (const auto& e : runs[k].weights.weights.influences(sv)) {
                const int i = rs.jointInput[e.joint], q = rs.sourceJoint[e.joint];
                const int r = redirect[std::size_t(i)][std::size_t(q)];
                if (r >= 0) row.push_back({std::uint32_t(target[std::size_t(r)]), e.weight});
            }
        }
        const bool changed = finishRow(row, params.weights.maxInfluences);
        if (prov.vertexInput[v] >= 0 && (changed || !oneToOne)) ++stats.remappedWeightRows;
        rows[v] = row;
    }
    // A vertex left without weights (its joints all dropped) takes its first neighbour's with weights.
    for (int pass = 0; pass < 64; ++pass) {
        bool any = false;
        for (std::size_t f = 0; f < out.mesh.faceCount(); ++f) {
            const auto idx = out.mesh.face(f);
            for (std::size_t c = 0; c < idx.size(); ++c) {
                const auto a = idx[c], b = idx[(c + 1) % idx.size()];
                if (rows[a].empty() && !rows[b].empty()) rows[a] = rows[b], any = true;
                if (rows[b].empty() && !rows[a].empty()) rows[b] = rows[a], any = true;
            }
        }
        if (!any) break;
    }
    for (auto& r : rows) {
        if (r.empty()) r.push_back({std::uint32_t(rootJoints(out.joints).front()), 1.0});
        out.weights.addVertex(r);
    }
    validateCharacter(out, out.name);
    stats.joinSeconds += secondsSince(joinStart);
    progress.report(1.0, "joining");
    stats.times.total = secondsSince(start);
    stats.peakMemoryBytes = peakResidentBytes();
    return result;
}

// ---------------------------------------------------------------------------------------

const core::ParamTable<FabricationParams>& fabricationParamTable()
{
    static const core::ParamTable<FabricationParams> t{
        {"fabrication-voxel-size", &FabricationParams::voxelSize, "mm", 0.0, 1e6,
         "voxel edge of the fabrication re-mesh; 0: the longest bounding-box side / 128"},
        {"fabrication-memory-limit", &FabricationParams::memoryLimitGiB, "GiB", 0.01, 1024.0,
         "refuse a fabrication re-mesh whose estimated peak memory exceeds this"},
        {"fabrication-components", &FabricationParams::components,
         "closed components of the fabrication mesh to keep: all, or the largest (one piece to mill)",
         {"all", "largest"}},
        {"fabrication-require-closed", &FabricationParams::requireClosed,
         "refuse a fabrication mesh with open or non-manifold edges (a voxel too coarse for a thin part)"},
    };
    return t;
}

core::Mesh fabricationMesh(const core::Mesh& composed, const FabricationParams& params, core::Progress& progress,
                           FabricationReport* report)
{
    fabricationParamTable().validate(params, "fabrication");
    if (params.components != "all" && params.components != "largest")
        throw core::UsageError("fabrication parameter components = '" + params.components + "' is not all or largest");
    if (composed.faceCount() == 0) throw core::InputError("fabrication mesh: the composed mesh has no faces");
    composed.validate("fabrication mesh input");
    FabricationReport rep;
    const Topology before = topology(composed);
    rep.inputComponents = before.components;
    rep.inputBorderEdges = before.border;
    const core::Vec3 size = composed.bounds().size();
    rep.voxelSize = params.voxelSize > 0.0 ? params.voxelSize : size.maxCoeff() / 128.0;
    if (!(rep.voxelSize > 0.0)) throw core::InputError("fabrication mesh: the composed mesh has no extent");
    // Every face is a field face: select 3/4 is in (0.5, 1), the Remove rule of fieldFaces.
    BlendInput in;
    in.mesh = composed;
    in.select.assign(composed.vertexCount(), 0.75);
    in.faceClass.assign(composed.faceCount(), FaceClass::Blended);
    BlendFieldParams bp;
    bp.voxelSize = rep.voxelSize;
    bp.memoryLimitGiB = params.memoryLimitGiB;
    bp.ringVoxels = 0.0;
    core::SubProgress fieldProgress(progress, 0.0, 0.9);
    std::vector<BlendInput> inputs;
    inputs.push_back(std::move(in));
    const BlendField field(std::move(inputs), Operation::Remove, bp, fieldProgress);
    progress.report(0.9, "fabrication mesh");
    const core::Mesh closed = field.closedSurface();
    core::Mesh tri;
    tri.units = composed.units;
    tri.vertices = closed.vertices;
    const auto triangles = closed.triangles();
    // Components by vertex connectivity, to drop specks.
    core::Mesh all = tri;
    for (const auto& t : triangles) all.addTriangle(t[0], t[1], t[2]);
    const Topology parts = topology(all);
    std::vector<std::size_t> perComponent(parts.components, 0);
    for (const auto& t : triangles) ++perComponent[parts.vertexComponent[t[0]]];
    std::vector<std::int64_t> remap(tri.vertices.size(), -1);
    core::Mesh outMesh;
    outMesh.units = composed.units;
    const std::size_t largest =
        std::size_t(std::max_element(perComponent.begin(), perComponent.end()) - perComponent.begin());
    for (const auto& t : triangles) {
        if (params.components == "largest" && parts.vertexComponent[t[0]] != largest) {
            ++rep.droppedTriangles;
            continue;
        }
        std::array<core::Index, 3> c{};
        for (int k = 0; k < 3; ++k) {
            if (remap[t[std::size_t(k)]] < 0) remap[t[std::size_t(k)]] = outMesh.addVertex(tri.vertices[t[std::size_t(k)]]);
            c[std::size_t(k)] = core::Index(remap[t[std::size_t(k)]]);
        }
        outMesh.addTriangle(c[0], c[1], c[2]);
    }
    const Topology after = topology(outMesh);
    rep.components = after.components;
    rep.borderEdges = after.border;
    rep.nonManifoldEdges = after.nonManifold;
    if (report) *report = rep;
    if (params.requireClosed && (rep.borderEdges > 0 || rep.nonManifoldEdges > 0))
        throw core::InputError("fabrication mesh: the re-mesh at voxel " + core::formatNumber(rep.voxelSize) + " has " +
                               std::to_string(rep.borderEdges) + " open and " + std::to_string(rep.nonManifoldEdges) +
                               " non-manifold edges; use a smaller --fabrication-voxel-size");
    progress.report(1.0, "fabrication mesh");
    return outMesh;
}

} // namespace fresa::composer
