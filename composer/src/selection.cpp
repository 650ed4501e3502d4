// Fresa — SkinMixer vertex select values (seed 4.2.2) and preserved/discarded faces (seed 4.2.3).
// SPDX-License-Identifier: GPL-3.0-or-later
#include "fresa/composer/selection.hpp"

#include "fresa/core/error.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <string>
#include <tuple>
#include <utility>

namespace fresa::composer {

namespace {

std::string jointLabel(const Character& c, int j) { return "joint " + std::to_string(j) + " '" + c.joints[j].name + "'"; }

/// Vertex neighbours through polygon edges, compressed rows, ascending and unique.
struct VertexAdjacency {
    std::vector<std::uint32_t> start, neighbours;
};

VertexAdjacency vertexAdjacency(const core::Mesh& mesh)
{
    const std::size_t V = mesh.vertexCount();
    std::vector<std::pair<std::uint32_t, std::uint32_t>> pairs;
    pairs.reserve(2 * mesh.faceIndices.size());
    for (std::size_t f = 0; f < mesh.faceCount(); ++f) {
        const auto idx = mesh.face(f);
        for (std::size_t k = 0; k < idx.size(); ++k) {
            const std::uint32_t a = idx[k], b = idx[(k + 1) % idx.size()];
            if (a == b) continue;
            pairs.emplace_back(a, b);
            pairs.emplace_back(b, a);
        }
    }
    std::sort(pairs.begin(), pairs.end());
    pairs.erase(std::unique(pairs.begin(), pairs.end()), pairs.end());
    VertexAdjacency adj;
    adj.start.assign(V + 1, 0);
    for (const auto& p : pairs) ++adj.start[p.first + 1];
    for (std::size_t v = 0; v < V; ++v) adj.start[v + 1] += adj.start[v];
    adj.neighbours.resize(pairs.size());
    for (std::size_t i = 0; i < pairs.size(); ++i) adj.neighbours[i] = pairs[i].second;
    return adj;
}

std::uint32_t findRoot(std::vector<std::uint32_t>& parent, std::uint32_t x)
{
    while (parent[x] != x) {
        parent[x] = parent[parent[x]];
        x = parent[x];
    }
    return x;
}

void checkCharacter(const Character& c)
{
    const std::string who = c.name.empty() ? std::string("character") : "character '" + c.name + "'";
    if (c.weights.entries.empty())
        throw core::InputError(who + " has no skinning weights; a SkinMixer operation needs a rigged character");
    if (c.weights.vertexCount() != c.mesh.vertexCount()) {
        throw core::InputError(who + " has " + std::to_string(c.weights.vertexCount()) + " weight rows for " +
                               std::to_string(c.mesh.vertexCount()) + " vertices");
    }
    for (std::size_t v = 0; v < c.weights.vertexCount(); ++v)
        for (const Influence& in : c.weights.influences(v))
            if (in.joint >= c.joints.size()) {
                throw core::InputError(who + ": vertex " + std::to_string(v) + " has a weight for joint " +
                                       std::to_string(in.joint) + ", but the skeleton has " +
                                       std::to_string(c.joints.size()) + " joints");
            }
    c.mesh.validate(who);
}

} // namespace

const char* operationName(Operation op)
{
    switch (op) {
    case Operation::Remove: return "remove";
    case Operation::Detach: return "detach";
    case Operation::Replace: return "replace";
    }
    return "?";
}

const core::ParamTable<SelectionParams>& selectionParamTable()
{
    static const core::ParamTable<SelectionParams> table{
        {"threshold", &SelectionParams::threshold, "", 0.5, 1.0,
         "t of seed 4.2.2: the weight function is smoothed where 1-t < w < t (seed: 0.99)"},
        {"rigidity", &SelectionParams::rigidity, "", 0.5, 1.0,
         "r of eq. 4.3: a component is rigid when 1-r <= w_min and w_max >= r (seed: 0.8)"},
        {"hardness", &SelectionParams::hardness, "", -1.0, 1.0,
         "h of eq. 4.2, strictly between -1 and 1: > 0 keeps more surface, < 0 less (0: s = w)"},
        {"smoothing-iterations", &SelectionParams::smoothingIterations, "", 0, 100000,
         "Laplacian smoothing steps of the weight function (seed 4.2.2)"},
        {"morphology-iterations", &SelectionParams::morphologyIterations, "", 0, 1000,
         "size of the opening and closing of the preserved and discarded faces (seed 4.2.3)"},
        {"select-epsilon", &SelectionParams::selectEpsilon, "", 0.0, 0.5,
         "a face's mean select value within this of 1 (0) counts as preserved (discarded)"},
        {"rigid-components", &SelectionParams::rigidComponents,
         "keep or discard rigid connected components whole (eq. 4.3)"}};
    return table;
}

std::vector<std::uint8_t> survivingJoints(const Character& c, const JointOperation& op)
{
    const int J = static_cast<int>(c.joints.size());
    if (op.joint < 0 || op.joint >= J) {
        throw core::UsageError(std::string(operationName(op.operation)) + ": joint index " + std::to_string(op.joint) +
                               " is out of range (the skeleton has " + std::to_string(J) + " joints)");
    }
    if (c.joints[op.joint].parent < 0) {
        throw core::UsageError(std::string(operationName(op.operation)) + ": " + jointLabel(c, op.joint) +
                               " is a root; operations need a joint that is neither root nor leaf (seed 4.1)");
    }
    bool leaf = true;
    for (const Joint& joint : c.joints) leaf = leaf && joint.parent != op.joint;
    if (leaf) {
        throw core::UsageError(std::string(operationName(op.operation)) + ": " + jointLabel(c, op.joint) +
                               " is a leaf; operations need a joint that is neither root nor leaf (seed 4.1)");
    }
    // In subtree(j) iff walking up the parents reaches j (bounded: a cycle cannot loop).
    std::vector<std::uint8_t> inSubtree(J, 0);
    for (int x = 0; x < J; ++x) {
        int y = x;
        for (int steps = 0; y >= 0 && y < J && steps <= J; ++steps) {
            if (y == op.joint) {
                inSubtree[x] = 1;
                break;
            }
            y = c.joints[y].parent;
        }
    }
    const bool keepSubtree =
        op.operation == Operation::Detach || (op.operation == Operation::Replace && op.role == ReplaceRole::Donor);
    std::vector<std::uint8_t> k(J);
    for (int x = 0; x < J; ++x) k[x] = keepSubtree ? inSubtree[x] : std::uint8_t(1 - inSubtree[x]);
    return k;
}

FaceAdjacency faceAdjacency(const core::Mesh& mesh)
{
    // (edge min, edge max, face) triples sorted: faces sharing an edge are consecutive.
    struct EdgeFace {
        std::uint32_t a, b, f;
        bool operator<(const EdgeFace& o) const { return std::tie(a, b, f) < std::tie(o.a, o.b, o.f); }
    };
    std::vector<EdgeFace> edges;
    edges.reserve(mesh.faceIndices.size());
    for (std::size_t f = 0; f < mesh.faceCount(); ++f) {
        const auto idx = mesh.face(f);
        for (std::size_t k = 0; k < idx.size(); ++k) {
            const std::uint32_t a = idx[k], b = idx[(k + 1) % idx.size()];
            if (a != b) edges.push_back({std::min(a, b), std::max(a, b), static_cast<std::uint32_t>(f)});
        }
    }
    std::sort(edges.begin(), edges.end());
    std::vector<std::pair<std::uint32_t, std::uint32_t>> pairs;
    for (std::size_t i = 0; i < edges.size();) {
        std::size_t j = i;
        while (j < edges.size() && edges[j].a == edges[i].a && edges[j].b == edges[i].b) ++j;
        for (std::size_t p = i; p < j; ++p)
            for (std::size_t q = i; q < j; ++q)
                if (edges[p].f != edges[q].f) pairs.emplace_back(edges[p].f, edges[q].f);
        i = j;
    }
    std::sort(pairs.begin(), pairs.end());
    pairs.erase(std::unique(pairs.begin(), pairs.end()), pairs.end());
    FaceAdjacency adj;
    adj.start.assign(mesh.faceCount() + 1, 0);
    for (const auto& p : pairs) ++adj.start[p.first + 1];
    for (std::size_t f = 0; f < mesh.faceCount(); ++f) adj.start[f + 1] += adj.start[f];
    adj.neighbours.resize(pairs.size());
    for (std::size_t i = 0; i < pairs.size(); ++i) adj.neighbours[i] = pairs[i].second;
    return adj;
}

void erodeFaces(const FaceAdjacency& adjacency, std::vector<std::uint8_t>& mask, int iterations)
{
    std::vector<std::uint8_t> next(mask.size());
    for (int it = 0; it < iterations; ++it) {
        for (std::size_t f = 0; f < mask.size(); ++f) {
            bool keep = mask[f] != 0;
            for (const std::uint32_t g : adjacency.of(f)) keep = keep && mask[g] != 0;
            next[f] = keep;
        }
        mask.swap(next);
    }
}

void dilateFaces(const FaceAdjacency& adjacency, std::vector<std::uint8_t>& mask, int iterations,
                 std::span<const std::uint8_t> allowed)
{
    std::vector<std::uint8_t> next(mask.size());
    for (int it = 0; it < iterations; ++it) {
        for (std::size_t f = 0; f < mask.size(); ++f) {
            bool in = mask[f] != 0;
            if (!in && (allowed.empty() || allowed[f] != 0))
                for (const std::uint32_t g : adjacency.of(f)) in = in || mask[g] != 0;
            next[f] = in;
        }
        mask.swap(next);
    }
}

void openFaces(const FaceAdjacency& adjacency, std::vector<std::uint8_t>& mask, int iterations)
{
    erodeFaces(adjacency, mask, iterations);
    dilateFaces(adjacency, mask, iterations);
}

void closeFaces(const FaceAdjacency& adjacency, std::vector<std::uint8_t>& mask, int iterations,
                std::span<const std::uint8_t> allowed)
{
    // The closing must not lose faces of the set: erosion is done on the dilated set, and
    // every original face has all its neighbours there, so the result contains the input.
    dilateFaces(adjacency, mask, iterations, allowed);
    erodeFaces(adjacency, mask, iterations);
}

Selection computeSelection(const Character& c, const JointOperation& op, const SelectionParams& params,
                           core::Progress& progress)
{
    selectionParamTable().validate(params, "selection");
    if (!(params.hardness > -1.0 && params.hardness < 1.0)) {
        throw core::UsageError("selection parameter hardness = " + core::formatNumber(params.hardness) +
                               " must be strictly between -1 and 1 (eq. 4.2)");
    }
    checkCharacter(c);
    Selection sel;
    sel.survivingJoints = survivingJoints(c, op);
    progress.report(0.0, "select values");

    const std::size_t V = c.mesh.vertexCount();
    // Eq. 4.1: w(v) = sum_j W(v, j) k(j), clamped against rounding of normalised weights.
    sel.weight.assign(V, 0.0);
    for (std::size_t v = 0; v < V; ++v) {
        double w = 0.0;
        for (const Influence& in : c.weights.influences(v))
            if (sel.survivingJoints[in.joint]) w += in.weight;
        sel.weight[v] = std::clamp(w, 0.0, 1.0);
    }

    // Laplacian smoothing (seed 4.2.2) of the values strictly between 1 - t and t; the
    // values near 0 and 1 are the boundary conditions. Jacobi steps, so the result does not
    // depend on the vertex order.
    const double t = params.threshold;
    const VertexAdjacency vadj = vertexAdjacency(c.mesh);
    std::vector<std::uint32_t> freeVertices;
    for (std::size_t v = 0; v < V; ++v)
        if (sel.weight[v] > 1.0 - t && sel.weight[v] < t && vadj.start[v + 1] > vadj.start[v])
            freeVertices.push_back(static_cast<std::uint32_t>(v));
    sel.smoothedWeight = sel.weight;
    std::vector<double> next = sel.smoothedWeight;
    for (int it = 0; it < params.smoothingIterations && !freeVertices.empty(); ++it) {
        for (const std::uint32_t v : freeVertices) {
            double sum = 0.0;
            for (std::uint32_t k = vadj.start[v]; k < vadj.start[v + 1]; ++k) sum += sel.smoothedWeight[vadj.neighbours[k]];
            const double mean = sum / double(vadj.start[v + 1] - vadj.start[v]);
            // Damped step (factor 1/2): plain averaging oscillates on bipartite meshes such
            // as quad tubes with an even number of sides.
            next[v] = 0.5 * (sel.smoothedWeight[v] + mean);
        }
        sel.smoothedWeight.swap(next);
        for (const std::uint32_t v : freeVertices) next[v] = sel.smoothedWeight[v];
        if (it % 16 == 15) progress.check();
    }

    // Eq. 4.2: s = w^((1 - o) / o), o = (h + 1) / 2.
    const double o = 0.5 * (params.hardness + 1.0);
    const double exponent = (1.0 - o) / o;
    sel.select.resize(V);
    for (std::size_t v = 0; v < V; ++v) sel.select[v] = std::pow(sel.smoothedWeight[v], exponent);
    progress.report(0.4, "rigid components");

    // Connected components through the faces; numbered by their smallest vertex.
    std::vector<std::uint32_t> parent(V);
    std::iota(parent.begin(), parent.end(), 0u);
    for (std::size_t f = 0; f < c.mesh.faceCount(); ++f) {
        const auto idx = c.mesh.face(f);
        for (std::size_t k = 1; k < idx.size(); ++k) {
            const std::uint32_t a = findRoot(parent, idx[0]), b = findRoot(parent, idx[k]);
            if (a != b) parent[std::max(a, b)] = std::min(a, b);
        }
    }
    sel.vertexComponent.assign(V, -1);
    for (std::size_t v = 0; v < V; ++v) {
        const std::uint32_t root = findRoot(parent, static_cast<std::uint32_t>(v));
        if (root == v) {
            sel.vertexComponent[v] = static_cast<std::int32_t>(sel.components.size());
            sel.components.push_back({0, INFINITY, -INFINITY, 0.0, false, false});
        } else {
            sel.vertexComponent[v] = sel.vertexComponent[root];  // root < v: already numbered
        }
        SelectionComponent& comp = sel.components[sel.vertexComponent[v]];
        ++comp.vertices;
        comp.weightMin = std::min(comp.weightMin, sel.weight[v]);
        comp.weightMax = std::max(comp.weightMax, sel.weight[v]);
        comp.meanSelect += sel.select[v];
    }
    for (SelectionComponent& comp : sel.components) {
        comp.meanSelect /= double(comp.vertices);
        // Eq. 4.3 as the seed states it.
        comp.rigid = params.rigidComponents && 1.0 - params.rigidity <= comp.weightMin && comp.weightMax >= params.rigidity;
        comp.kept = comp.rigid && comp.meanSelect > 0.5;
    }
    for (std::size_t v = 0; v < V; ++v) {
        const SelectionComponent& comp = sel.components[sel.vertexComponent[v]];
        if (comp.rigid) sel.select[v] = comp.kept ? 1.0 : 0.0;
    }
    progress.report(0.6, "faces");

    // Seed 4.2.3: preserved faces have mean select value 1, discarded ones 0.
    const std::size_t F = c.mesh.faceCount();
    std::vector<std::uint8_t> preserved(F, 0), discarded(F, 0);
    sel.rawFaceClass.assign(F, FaceClass::Blended);
    for (std::size_t f = 0; f < F; ++f) {
        const auto idx = c.mesh.face(f);
        double mean = 0.0;
        for (const core::Index v : idx) mean += sel.select[v];
        mean /= double(idx.size());
        if (mean >= 1.0 - params.selectEpsilon) {
            preserved[f] = 1;
            sel.rawFaceClass[f] = FaceClass::Preserved;
        } else if (mean <= params.selectEpsilon) {
            discarded[f] = 1;
            sel.rawFaceClass[f] = FaceClass::Discarded;
        }
    }

    // Regularisation: opening then closing ([CKS00]), first of the preserved set, then of
    // the discarded set among the faces left unpreserved.
    const FaceAdjacency fadj = faceAdjacency(c.mesh);
    const int n = params.morphologyIterations;
    openFaces(fadj, preserved, n);
    closeFaces(fadj, preserved, n);
    progress.report(0.8, "faces");
    std::vector<std::uint8_t> notPreserved(F);
    for (std::size_t f = 0; f < F; ++f) {
        notPreserved[f] = !preserved[f];
        discarded[f] = discarded[f] && !preserved[f];
    }
    openFaces(fadj, discarded, n);
    closeFaces(fadj, discarded, n, notPreserved);

    sel.faceClass.assign(F, FaceClass::Blended);
    for (std::size_t f = 0; f < F; ++f) {
        if (preserved[f]) sel.faceClass[f] = FaceClass::Preserved;
        else if (discarded[f]) sel.faceClass[f] = FaceClass::Discarded;
        sel.preservedFaces += sel.faceClass[f] == FaceClass::Preserved;
        sel.discardedFaces += sel.faceClass[f] == FaceClass::Discarded;
        sel.blendedFaces += sel.faceClass[f] == FaceClass::Blended;
    }
    progress.report(1.0, "faces");
    return sel;
}

} // namespace fresa::composer
