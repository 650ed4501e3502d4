// Fresa — SkinMixer skinning weight transfer: joint maps, copy, blend by select values, fill-in (seed 4.2.6).
// SPDX-License-Identifier: GPL-3.0-or-later
#include "fresa/composer/weight_transfer.hpp"

#include "fresa/core/error.hpp"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <deque>
#include <limits>
#include <queue>
#include <string>
#include <utility>

namespace fresa::composer {

namespace {

/// A row counts as normalised when its sum is this close to 1 (then it is not divided, so
/// that copied rows stay bit-exact).
constexpr double kSumTolerance = 1e-12;

std::string inputName(std::span<const Character* const> inputs, std::size_t i)
{
    const std::string role = inputs.size() == 1 ? "input" : i == 0 ? "receiver" : "donor";
    return role + " '" + inputs[i]->name + "'";
}

/// Merges duplicate joints (summing in the row's order) and drops non-positive weights;
/// the result is sorted by increasing joint index.
void mergeByJoint(std::vector<Influence>& row)
{
    std::stable_sort(row.begin(), row.end(), [](const Influence& a, const Influence& b) { return a.joint < b.joint; });
    std::size_t out = 0;
    for (std::size_t k = 0; k < row.size();) {
        Influence acc = row[k];
        std::size_t e = k + 1;
        for (; e < row.size() && row[e].joint == acc.joint; ++e) acc.weight += row[e].weight;
        if (acc.weight > 0.0) row[out++] = acc;
        k = e;
    }
    row.resize(out);
}

void sortByWeight(std::vector<Influence>& row)
{
    std::sort(row.begin(), row.end(), [](const Influence& a, const Influence& b) {
        return a.weight != b.weight ? a.weight > b.weight : a.joint < b.joint;
    });
}

/// Step 5 on one row. Returns flags: bit 0 truncated, bit 1 renormalised; `cut` receives the
/// fraction of the weight cut by the cap.
int finishRow(std::vector<Influence>& row, int maxInfluences, double& cut)
{
    cut = 0.0;
    mergeByJoint(row);
    sortByWeight(row);
    int flags = 0;
    if (maxInfluences > 0 && row.size() > std::size_t(maxInfluences)) {
        double total = 0.0, kept = 0.0;
        for (std::size_t k = 0; k < row.size(); ++k) {
            total += row[k].weight;
            if (k < std::size_t(maxInfluences)) kept += row[k].weight;
        }
        cut = (total - kept) / total;
        row.resize(std::size_t(maxInfluences));
        flags |= 1;
    }
    if (row.empty()) return flags;
    double sum = 0.0;
    for (const Influence& in : row) sum += in.weight;
    if (std::abs(sum - 1.0) > kSumTolerance) {
        for (Influence& in : row) in.weight /= sum;
        flags |= 2;
    }
    return flags;
}

enum class Kind : std::uint8_t { Copied, Blended, NoOrigin, NoWeights };

struct RowInfo {
    Kind kind = Kind::Copied;
    bool exact = false;
    bool both = false;
    int flags = 0;
    double cut = 0.0;
};

} // namespace

const core::ParamTable<WeightTransferParams>& weightTransferParamTable()
{
    static const core::ParamTable<WeightTransferParams> table{
        {"max-influences", &WeightTransferParams::maxInfluences, "", 0, 1000,
         "joints kept per vertex (the largest weights, renormalised); 0: no cap; 4 fits glTF's JOINTS_0"},
        {"leaf-weights-to-parent", &WeightTransferParams::leafWeightsToParent,
         "a result leaf joint that had children in its input gives its weight to its parent (seed 4.2.6)"}};
    return table;
}

std::array<std::vector<int>, 2> completeMappings(const ResultSkeleton& skeleton,
                                                 std::span<const Character* const> inputs,
                                                 const JointMatchingParams& params)
{
    const std::size_t n = skeleton.mapping[1].empty() ? 1 : 2;
    if (inputs.size() != n)
        throw core::UsageError("joint mappings: the result skeleton comes from " + std::to_string(n) +
                               " character(s), " + std::to_string(inputs.size()) + " given");
    std::array<std::vector<int>, 2> out;
    for (std::size_t i = 0; i < n; ++i)
        out[i] =
            completeJointMapping(skeleton.joints, skeleton.mapping[i], inputs[i]->joints, Matrix4::Identity(), params);
    return out;
}

std::vector<int> weightTargets(const ResultSkeleton& skeleton, std::span<const Character* const> inputs,
                               bool leafWeightsToParent)
{
    const std::size_t R = skeleton.joints.size();
    for (std::size_t r = 0; r < R; ++r) {
        const int p = skeleton.joints[r].parent;
        if (p < -1 || p >= int(R))
            throw core::InputError("result skeleton: joint " + std::to_string(r) + " has parent " + std::to_string(p) +
                                   " out of range (" + std::to_string(R) + " joints)");
    }
    if (inputs.size() > 2) throw core::InputError("result skeleton: more than two inputs");
    for (std::size_t i = 0; i < inputs.size(); ++i)
        if (skeleton.mapping[i].size() != R)
            throw core::InputError("result skeleton: the construction mapping of " + inputName(inputs, i) + " has " +
                                   std::to_string(skeleton.mapping[i].size()) + " entries for " + std::to_string(R) +
                                   " joints");
    std::vector<int> targets(R);
    for (std::size_t r = 0; r < R; ++r) targets[r] = int(r);
    if (!leafWeightsToParent) return targets;
    const auto resultChildren = jointChildren(skeleton.joints);
    std::array<std::vector<std::vector<int>>, 2> inputChildren;
    for (std::size_t i = 0; i < inputs.size(); ++i) {
        for (const Joint& j : inputs[i]->joints)
            if (j.parent < -1 || j.parent >= int(inputs[i]->joints.size()))
                throw core::InputError(inputName(inputs, i) + ": joint '" + j.name + "' has a parent out of range");
        inputChildren[i] = jointChildren(inputs[i]->joints);
    }
    for (std::size_t r = 0; r < R; ++r) {
        if (!resultChildren[r].empty() || skeleton.joints[r].parent < 0) continue;
        bool hadChildren = false;
        for (std::size_t i = 0; i < inputs.size(); ++i) {
            const int q = skeleton.mapping[i][r];
            if (q < -1 || q >= int(inputChildren[i].size()))
                throw core::InputError("result skeleton: construction mapping entry " + std::to_string(q) +
                                       " of joint " + std::to_string(r) + " is out of range for " +
                                       inputName(inputs, i));
            hadChildren = hadChildren || (q >= 0 && !inputChildren[i][std::size_t(q)].empty());
        }
        if (hadChildren) targets[r] = skeleton.joints[r].parent;
    }
    return targets;
}

std::vector<std::vector<Influence>>
jointTransferMap(const std::vector<int>& gamma, const std::vector<Joint>& inputJoints, const std::vector<int>& targets)
{
    const std::size_t R = gamma.size(), Q = inputJoints.size();
    if (targets.size() != R)
        throw core::InputError("joint transfer: " + std::to_string(targets.size()) + " weight targets for " +
                               std::to_string(R) + " result joints");
    std::vector<std::vector<int>> members(Q);  // result joints mapped onto each input joint, ascending
    for (std::size_t r = 0; r < R; ++r) {
        if (gamma[r] < 0 || gamma[r] >= int(Q))
            throw core::InputError("joint transfer: mapping entry " + std::to_string(gamma[r]) + " of result joint " +
                                   std::to_string(r) + " is out of range (" + std::to_string(Q) +
                                   " input joints; the mapping must be complete)");
        if (targets[r] < 0 || targets[r] >= int(R))
            throw core::InputError("joint transfer: weight target of result joint " + std::to_string(r) +
                                   " is out of range");
        members[std::size_t(gamma[r])].push_back(int(r));
    }
    std::vector<std::vector<int>> neighbours(Q);  // parent first, then the children ascending
    for (std::size_t q = 0; q < Q; ++q) {
        const int p = inputJoints[q].parent;
        if (p < -1 || p >= int(Q))
            throw core::InputError("joint transfer: input joint '" + inputJoints[q].name +
                                   "' has a parent out of range");
        if (p >= 0) neighbours[q].push_back(p);
    }
    for (std::size_t q = 0; q < Q; ++q)
        if (inputJoints[q].parent >= 0) neighbours[std::size_t(inputJoints[q].parent)].push_back(int(q));
    for (std::size_t q = 0; q < Q; ++q)
        if (inputJoints[q].parent >= 0) std::sort(neighbours[q].begin() + 1, neighbours[q].end());
        else std::sort(neighbours[q].begin(), neighbours[q].end());

    // The input joint whose result joints take q's weight: q itself, its nearest ancestor in
    // the image, or the image joint nearest along the bones; -1 when none.
    auto carrier = [&](int q) -> int {
        if (!members[std::size_t(q)].empty()) return q;
        int a = inputJoints[std::size_t(q)].parent;
        for (std::size_t steps = 0; a >= 0 && steps < Q; ++steps) {
            if (!members[std::size_t(a)].empty()) return a;
            a = inputJoints[std::size_t(a)].parent;
        }
        std::vector<std::uint8_t> seen(Q, 0);
        std::deque<int> queue{q};
        seen[std::size_t(q)] = 1;
        while (!queue.empty()) {
            const int x = queue.front();
            queue.pop_front();
            for (int y : neighbours[std::size_t(x)]) {
                if (seen[std::size_t(y)]) continue;
                if (!members[std::size_t(y)].empty()) return y;
                seen[std::size_t(y)] = 1;
                queue.push_back(y);
            }
        }
        return -1;
    };

    std::vector<std::vector<Influence>> map(Q);
    for (std::size_t q = 0; q < Q; ++q) {
        const int c = carrier(int(q));
        if (c < 0) continue;
        const auto& m = members[std::size_t(c)];
        const double share = 1.0 / double(m.size());
        auto& row = map[q];
        for (int r : m) row.push_back({std::uint32_t(targets[std::size_t(r)]), share});
        mergeByJoint(row);
    }
    return map;
}

WeightTransferResult transferSkinWeights(const ResultSkeleton& skeleton, const std::array<std::vector<int>, 2>& gamma,
                                         std::span<const Character* const> inputs, const core::Mesh& mesh,
                                         std::span<const VertexSource> sources, const BlendField* field,
                                         const WeightTransferParams& params, core::Progress& progress)
{
    // --- Checks.
    weightTransferParamTable().validate(params, "weight transfer");
    if (!(params.threshold > 0.5 && params.threshold <= 1.0))
        throw core::UsageError("weight transfer parameter threshold = " + core::formatNumber(params.threshold) +
                               " is outside (0.5, 1]");
    const std::size_t n = skeleton.mapping[1].empty() ? 1 : 2;
    if (inputs.size() != n)
        throw core::UsageError("weight transfer: the result skeleton comes from " + std::to_string(n) +
                               " character(s), " + std::to_string(inputs.size()) + " given");
    const std::size_t R = skeleton.joints.size();
    for (std::size_t i = 0; i < n; ++i) {
        if (!inputs[i]) throw core::UsageError("weight transfer: input " + std::to_string(i) + " is null");
        if (gamma[i].size() != R)
            throw core::InputError("weight transfer: the joint mapping of " + inputName(inputs, i) + " has " +
                                   std::to_string(gamma[i].size()) + " entries for " + std::to_string(R) +
                                   " result joints");
        const Character& c = *inputs[i];
        if (c.weights.vertexCount() != c.mesh.vertexCount())
            throw core::InputError(inputName(inputs, i) + ": " + std::to_string(c.weights.vertexCount()) +
                                   " weight rows for " + std::to_string(c.mesh.vertexCount()) + " vertices");
        for (std::size_t v = 0; v < c.weights.vertexCount(); ++v)
            for (const Influence& in : c.weights.influences(v))
                if (in.joint >= c.joints.size() || !std::isfinite(in.weight) || in.weight < 0.0)
                    throw core::InputError(inputName(inputs, i) + ": vertex " + std::to_string(v) +
                                           " has an invalid weight (joint " + std::to_string(in.joint) + ", weight " +
                                           core::formatNumber(in.weight) + ")");
    }
    mesh.validate("weight transfer: result mesh");
    const std::size_t V = mesh.vertexCount();
    if (sources.size() != V)
        throw core::InputError("weight transfer: " + std::to_string(sources.size()) + " vertex sources for " +
                               std::to_string(V) + " result vertices");
    bool anyNew = false;
    for (std::size_t v = 0; v < V; ++v) {
        const VertexSource& s = sources[v];
        if (s.isNew()) {
            anyNew = true;
            continue;
        }
        if (s.input >= int(n) || s.vertex >= inputs[std::size_t(s.input)]->mesh.vertexCount())
            throw core::InputError("weight transfer: result vertex " + std::to_string(v) + " is tagged as vertex " +
                                   std::to_string(s.vertex) + " of input " + std::to_string(s.input) +
                                   ", which does not exist");
    }
    if (anyNew) {
        if (!field)
            throw core::InputError("weight transfer: the result mesh has new vertices but no blend field was given");
        if (field->inputs().size() != n)
            throw core::InputError("weight transfer: the blend field has " + std::to_string(field->inputs().size()) +
                                   " input(s), the operation " + std::to_string(n));
        for (std::size_t i = 0; i < n; ++i) {
            const core::Mesh& a = field->inputs()[i].mesh;
            const core::Mesh& b = inputs[i]->mesh;
            if (a.vertexCount() != b.vertexCount() || a.faceStart != b.faceStart || a.faceIndices != b.faceIndices)
                throw core::InputError("weight transfer: the blend field's mesh of " + inputName(inputs, i) +
                                       " is not the character's mesh (vertices or faces differ)");
        }
    }

    // --- 1. Joint transfer maps.
    progress.report(0.0, "joint maps");
    WeightTransferResult result;
    WeightTransferStatistics& st = result.stats;
    st.vertices = V;
    const std::vector<int> targets = weightTargets(skeleton, inputs, params.leafWeightsToParent);
    for (std::size_t r = 0; r < R; ++r) st.redirectedLeaves += targets[r] != int(r);
    std::array<std::vector<std::vector<Influence>>, 2> maps;
    for (std::size_t i = 0; i < n; ++i) {
        maps[i] = jointTransferMap(gamma[i], inputs[i]->joints, targets);
        for (const auto& m : maps[i]) st.droppedJoints[i] += m.empty();
    }

    // --- 2.–3. Preserved and new vertices, one row each (parallel, each row written once).
    progress.report(0.05, "preserved vertices");
    std::vector<std::vector<Influence>> rows(V);
    std::vector<RowInfo> info(V);
    const double t = params.threshold;
    const int cap = params.maxInfluences;
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, V, 512), [&](const tbb::blocked_range<std::size_t>& range) {
        progress.check();
        std::vector<double> lambda;
        for (std::size_t v = range.begin(); v != range.end(); ++v) {
            const VertexSource& s = sources[v];
            auto& row = rows[v];
            RowInfo& ri = info[v];
            if (!s.isNew()) {
                const std::size_t i = std::size_t(s.input);
                const auto in = inputs[i]->weights.influences(s.vertex);
                bool oneToOne = true;
                std::vector<std::uint32_t> used;
                for (const Influence& x : in) {
                    const auto& m = maps[i][x.joint];
                    oneToOne = oneToOne && m.size() == 1 && m[0].weight == 1.0;
                    for (const Influence& y : m) {
                        row.push_back({y.joint, x.weight * y.weight});
                        used.push_back(y.joint);
                    }
                }
                std::sort(used.begin(), used.end());
                oneToOne = oneToOne && std::adjacent_find(used.begin(), used.end()) == used.end();
                std::vector<Influence> expected;
                if (oneToOne) {
                    expected = row;
                    std::erase_if(expected, [](const Influence& x) { return !(x.weight > 0.0); });
                    sortByWeight(expected);
                }
                ri.kind = Kind::Copied;
                ri.flags = finishRow(row, cap, ri.cut);
                ri.exact = oneToOne && row == expected;
                if (row.empty()) ri.kind = Kind::NoWeights;
                continue;
            }
            const core::Vec3& p = mesh.vertices[v];
            const auto origin = field->origin(p);
            // Coefficients of W~_1, W~_2: eq. 4.14 (one input) or 4.13 with the cases of 4.5–4.7.
            std::array<double, 2> coef{0.0, 0.0};
            const bool has0 = origin[0].face >= 0, has1 = n == 2 && origin[1].face >= 0;
            if (has0 && has1) {
                const double S1 = origin[0].select, S2 = origin[1].select;
                if (S1 >= t && S2 < t) coef = {1.0, 0.0};               // eq. 4.5
                else if (S1 < t && S2 >= t) coef = {0.0, 1.0};          // eq. 4.6
                else if (S1 <= 1 - t && S2 <= 1 - t) coef = {0.5, 0.5};  // eq. 4.7
                else coef = {S1 / (S1 + S2), S2 / (S1 + S2)};           // eq. 4.13 (as 4.4)
            } else if (has0) {
                coef[0] = 1.0;
            } else if (has1) {
                coef[1] = 1.0;
            } else {
                ri.kind = Kind::NoOrigin;
                continue;
            }
            for (std::size_t i = 0; i < n; ++i) {
                if (coef[i] == 0.0) continue;
                const core::Mesh& m = field->inputs()[i].mesh;
                const std::size_t f = std::size_t(origin[i].face);
                polygonWeights(m, f, p, lambda);
                const auto corners = m.face(f);
                for (std::size_t k = 0; k < corners.size(); ++k) {
                    const double a = coef[i] * lambda[k];
                    if (a == 0.0) continue;
                    for (const Influence& x : inputs[i]->weights.influences(corners[k]))
                        for (const Influence& y : maps[i][x.joint]) row.push_back({y.joint, a * x.weight * y.weight});
                }
            }
            ri.kind = Kind::Blended;
            ri.both = coef[0] > 0.0 && coef[1] > 0.0;
            ri.flags = finishRow(row, cap, ri.cut);
            if (row.empty()) ri.kind = Kind::NoWeights;
        }
    });
    progress.report(0.7, "new vertices");

    // --- 4. Fill-in: the nearest weighted vertex along the edges, else in space.
    progress.report(0.75, "fill-in");
    std::vector<std::int64_t> from(V, -1);  // weighted vertex whose row a vertex takes
    std::size_t weighted = 0;
    for (std::size_t v = 0; v < V; ++v)
        if (!rows[v].empty()) {
            from[v] = std::int64_t(v);
            ++weighted;
        }
    if (weighted == 0)
        throw core::InputError("weight transfer: no vertex of the result received a skinning weight (are the inputs' "
                               "weights empty, or do the new vertices lie outside the blend field?)");
    if (weighted < V) {
        // Edges of the faces, compressed rows (duplicates harmless for Dijkstra).
        std::vector<std::uint32_t> degree(V + 1, 0);
        for (std::size_t f = 0; f < mesh.faceCount(); ++f) {
            const auto idx = mesh.face(f);
            for (std::size_t k = 0; k < idx.size(); ++k) {
                ++degree[idx[k]];
                ++degree[idx[(k + 1) % idx.size()]];
            }
        }
        std::vector<std::uint32_t> start(V + 1, 0);
        for (std::size_t v = 0; v < V; ++v) start[v + 1] = start[v] + degree[v];
        std::vector<core::Index> adj(start[V]);
        std::vector<std::uint32_t> fill(start.begin(), start.end() - 1);
        for (std::size_t f = 0; f < mesh.faceCount(); ++f) {
            const auto idx = mesh.face(f);
            for (std::size_t k = 0; k < idx.size(); ++k) {
                const core::Index a = idx[k], b = idx[(k + 1) % idx.size()];
                adj[fill[a]++] = b;
                adj[fill[b]++] = a;
            }
        }
        // Multi-source Dijkstra with labels (distance, source index), compared lexicographically.
        const double inf = std::numeric_limits<double>::infinity();
        std::vector<double> dist(V, inf);
        using Item = std::pair<double, std::pair<std::int64_t, core::Index>>;
        std::priority_queue<Item, std::vector<Item>, std::greater<>> heap;
        for (std::size_t v = 0; v < V; ++v)
            if (from[v] >= 0) {
                dist[v] = 0.0;
                heap.push({0.0, {from[v], core::Index(v)}});
            }
        std::vector<std::uint8_t> done(V, 0);
        while (!heap.empty()) {
            const auto [d, label] = heap.top();
            heap.pop();
            const auto [src, x] = label;
            if (done[x] || d != dist[x] || src != from[x]) continue;
            done[x] = 1;
            for (std::uint32_t e = start[x]; e < start[x + 1]; ++e) {
                const core::Index y = adj[e];
                if (done[y] || !rows[y].empty()) continue;
                const double nd = d + (mesh.vertices[x] - mesh.vertices[y]).norm();
                if (nd < dist[y] || (nd == dist[y] && src < from[y])) {
                    dist[y] = nd;
                    from[y] = src;
                    heap.push({nd, {src, y}});
                }
            }
        }
        progress.check();
        std::vector<core::Index> sourcesList;
        sourcesList.reserve(weighted);
        for (std::size_t v = 0; v < V; ++v)
            if (!rows[v].empty()) sourcesList.push_back(core::Index(v));
        for (std::size_t v = 0; v < V; ++v) {
            if (!rows[v].empty()) continue;
            if (from[v] >= 0) {
                ++st.filledAlongEdges;
                continue;
            }
            double best = inf;
            for (core::Index w : sourcesList) {
                const double d2 = (mesh.vertices[w] - mesh.vertices[v]).squaredNorm();
                if (d2 < best) {
                    best = d2;
                    from[v] = std::int64_t(w);
                }
            }
            ++st.filledBySpace;
        }
        for (std::size_t v = 0; v < V; ++v)
            if (rows[v].empty()) rows[v] = rows[std::size_t(from[v])];
    }

    // --- 5. Assemble (rows are already normalised) and count.
    progress.report(0.9, "normalising");
    result.weights.start.reserve(V + 1);
    for (std::size_t v = 0; v < V; ++v) {
        result.weights.addVertex(rows[v]);
        const RowInfo& ri = info[v];
        switch (ri.kind) {
        case Kind::Copied:
            ++st.copied;
            st.copiedExactly += ri.exact;
            break;
        case Kind::Blended:
            ++st.blended;
            st.blendedBoth += ri.both;
            break;
        case Kind::NoOrigin: ++st.noOrigin; break;
        case Kind::NoWeights: ++st.noWeights; break;
        }
        st.truncated += (ri.flags & 1) != 0;
        st.renormalised += (ri.flags & 2) != 0;
        st.maxTruncatedWeight = std::max(st.maxTruncatedWeight, ri.cut);
    }
    progress.report(1.0, "normalising");
    return result;
}

} // namespace fresa::composer
