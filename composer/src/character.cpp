// Fresa — rigged characters: weights, skeleton helpers, validation, the joint tree printout.
//
// SPDX-License-Identifier: GPL-3.0-or-later
#include "fresa/composer/character.hpp"
#include "fresa/composer/character_io.hpp"

#include "fresa/core/error.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <sstream>
#include <string_view>

namespace fresa::composer {

void SkinWeights::addVertex(std::span<const Influence> influences)
{
    entries.insert(entries.end(), influences.begin(), influences.end());
    start.push_back(static_cast<std::uint32_t>(entries.size()));
}

double SkinWeights::sum(std::size_t v) const
{
    double s = 0.0;
    for (const Influence& in : influences(v)) s += in.weight;
    return s;
}

WeightNormalisation normaliseWeights(SkinWeights& weights, double tolerance)
{
    WeightNormalisation result;
    result.vertices = weights.vertexCount();
    std::vector<Influence> out;
    out.reserve(weights.entries.size());
    std::vector<std::uint32_t> start;
    start.reserve(weights.start.size());
    start.push_back(0);
    std::vector<Influence> row;
    for (std::size_t v = 0; v < weights.vertexCount(); ++v) {
        const auto in = weights.influences(v);
        row.assign(in.begin(), in.end());
        // Merge duplicates: sort by joint, then sum runs.
        std::sort(row.begin(), row.end(), [](const Influence& a, const Influence& b) { return a.joint < b.joint; });
        std::size_t w = 0;
        for (std::size_t i = 0; i < row.size(); ++i) {
            if (w > 0 && row[w - 1].joint == row[i].joint) {
                row[w - 1].weight += row[i].weight;
                ++result.mergedDuplicates;
            } else {
                row[w++] = row[i];
            }
        }
        row.resize(w);
        const auto zeroEnd = std::remove_if(row.begin(), row.end(), [](const Influence& x) { return !(x.weight > 0.0); });
        result.droppedZeroWeights += static_cast<std::size_t>(row.end() - zeroEnd);
        row.erase(zeroEnd, row.end());
        double sum = 0.0;
        for (const Influence& x : row) sum += x.weight;  // joint order: deterministic
        if (row.empty()) {
            ++result.unweightedVertices;
        } else {
            const double deviation = std::abs(sum - 1.0);
            result.maxDeviation = std::max(result.maxDeviation, deviation);
            if (deviation > tolerance) ++result.offVertices;
            for (Influence& x : row) x.weight /= sum;
            std::sort(row.begin(), row.end(), [](const Influence& a, const Influence& b) {
                return a.weight != b.weight ? a.weight > b.weight : a.joint < b.joint;
            });
        }
        out.insert(out.end(), row.begin(), row.end());
        start.push_back(static_cast<std::uint32_t>(out.size()));
    }
    weights.entries = std::move(out);
    weights.start = std::move(start);
    return result;
}

std::vector<int> rootJoints(const std::vector<Joint>& joints)
{
    std::vector<int> roots;
    for (std::size_t j = 0; j < joints.size(); ++j)
        if (joints[j].parent < 0) roots.push_back(static_cast<int>(j));
    return roots;
}

std::vector<std::vector<int>> jointChildren(const std::vector<Joint>& joints)
{
    std::vector<std::vector<int>> children(joints.size());
    for (std::size_t j = 0; j < joints.size(); ++j) {
        const int p = joints[j].parent;
        if (p >= 0 && static_cast<std::size_t>(p) < joints.size()) children[static_cast<std::size_t>(p)].push_back(static_cast<int>(j));
    }
    return children;
}

namespace {

/// Joints in depth-first pre-order (roots in index order, children in index order).
std::vector<int> preorder(const std::vector<Joint>& joints)
{
    const auto children = jointChildren(joints);
    std::vector<int> order;
    order.reserve(joints.size());
    std::vector<int> stack;
    const auto roots = rootJoints(joints);
    for (auto it = roots.rbegin(); it != roots.rend(); ++it) stack.push_back(*it);
    while (!stack.empty()) {
        const int j = stack.back();
        stack.pop_back();
        order.push_back(j);
        const auto& c = children[static_cast<std::size_t>(j)];
        for (auto it = c.rbegin(); it != c.rend(); ++it) stack.push_back(*it);
    }
    return order;
}

} // namespace

void updateGlobalRest(std::vector<Joint>& joints)
{
    for (const int j : preorder(joints)) {
        Joint& joint = joints[static_cast<std::size_t>(j)];
        joint.globalRest = joint.parent < 0 ? joint.localRest
                                            : Matrix4(joints[static_cast<std::size_t>(joint.parent)].globalRest * joint.localRest);
    }
}

std::vector<int> jointDepths(const std::vector<Joint>& joints)
{
    std::vector<int> depth(joints.size(), 0);
    for (const int j : preorder(joints)) {
        const int p = joints[static_cast<std::size_t>(j)].parent;
        depth[static_cast<std::size_t>(j)] = p < 0 ? 0 : depth[static_cast<std::size_t>(p)] + 1;
    }
    return depth;
}

std::vector<std::size_t> influencedVertexCounts(const Character& character)
{
    std::vector<std::size_t> count(character.joints.size(), 0);
    for (const Influence& in : character.weights.entries)
        if (in.weight > 0.0 && in.joint < count.size()) ++count[in.joint];
    return count;
}

int findJoint(const Character& character, const std::string& name)
{
    for (std::size_t j = 0; j < character.joints.size(); ++j)
        if (character.joints[j].name == name) return static_cast<int>(j);
    return -1;
}

void validateCharacter(const Character& character, const std::string& source)
{
    character.mesh.validate(source);
    const auto& joints = character.joints;
    if (joints.empty()) throw core::InputError(source, "the skeleton has no joints");
    std::map<std::string_view, std::size_t> names;
    for (std::size_t j = 0; j < joints.size(); ++j) {
        const Joint& joint = joints[j];
        if (joint.name.empty()) throw core::InputError(source, "joint " + std::to_string(j) + " has no name");
        const auto [it, inserted] = names.emplace(joint.name, j);
        if (!inserted)
            throw core::InputError(source, "joints " + std::to_string(it->second) + " and " + std::to_string(j) +
                                               " are both named '" + joint.name + "'");
        if (joint.parent < -1 || joint.parent >= static_cast<int>(joints.size()) || joint.parent == static_cast<int>(j))
            throw core::InputError(source, "joint " + std::to_string(j) + " ('" + joint.name + "') has parent index " +
                                               std::to_string(joint.parent) + ", outside 0.." +
                                               std::to_string(joints.size() - 1));
        if (!joint.localRest.allFinite() || !joint.globalRest.allFinite() || !joint.inverseBind.allFinite())
            throw core::InputError(source, "joint '" + joint.name + "' has a non-finite transform");
    }
    // Cycle check: a chain of parents longer than the joint count must revisit a joint.
    for (std::size_t j = 0; j < joints.size(); ++j) {
        std::size_t k = j, steps = 0;
        while (joints[k].parent >= 0) {
            k = static_cast<std::size_t>(joints[k].parent);
            if (++steps > joints.size())
                throw core::InputError(source, "the skeleton is not a tree: the parent links above joint '" +
                                                   joints[j].name + "' form a cycle");
        }
    }
    const SkinWeights& w = character.weights;
    if (w.start.empty() || w.start.front() != 0 || w.vertexCount() != character.mesh.vertexCount() ||
        w.start.back() != w.entries.size())
        throw core::InputError(source, "the skinning weights have " + std::to_string(w.start.empty() ? 0 : w.vertexCount()) +
                                           " rows for " + std::to_string(character.mesh.vertexCount()) + " vertices");
    for (std::size_t v = 0; v < w.vertexCount(); ++v) {
        if (w.start[v] > w.start[v + 1]) throw core::InputError(source, "the skinning weight rows are not ordered");
        for (const Influence& in : w.influences(v)) {
            if (in.joint >= joints.size())
                throw core::InputError(source, "vertex " + std::to_string(v) + " is weighted to joint " +
                                                   std::to_string(in.joint) + " of " + std::to_string(joints.size()));
            if (!std::isfinite(in.weight) || in.weight < 0.0)
                throw core::InputError(source, "vertex " + std::to_string(v) + " has weight " + std::to_string(in.weight) +
                                                   " on joint '" + joints[in.joint].name + "' (weights must be finite and >= 0)");
        }
    }
}

std::string skeletonTree(const Character& character)
{
    const auto& joints = character.joints;
    const auto counts = influencedVertexCounts(character);
    const auto roots = rootJoints(joints);
    const auto depth = jointDepths(joints);
    std::ostringstream out;
    out << character.name << ": " << joints.size() << (joints.size() == 1 ? " joint, " : " joints, ") << roots.size()
        << (roots.size() == 1 ? " root, " : " roots, ") << character.mesh.vertexCount() << " vertices, "
        << character.mesh.faceCount() << " faces\n";
    for (const int j : preorder(joints)) {
        const auto ju = static_cast<std::size_t>(j);
        out << std::string(static_cast<std::size_t>(2 * depth[ju]), ' ') << '[' << j << "] " << joints[ju].name << " ("
            << counts[ju] << (counts[ju] == 1 ? " vertex)\n" : " vertices)\n");
    }
    return out.str();
}

namespace {

std::string lowerExtension(const std::filesystem::path& path)
{
    std::string ext = path.extension().string();
    for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    return ext;
}

} // namespace

Character loadCharacter(const std::filesystem::path& path, const LoadOptions& options, LoadReport* report,
                        core::Progress* progress)
{
    const std::string ext = lowerExtension(path);
    if (ext == ".gltf" || ext == ".glb") return loadGltfCharacter(path, options, report, progress);
    return loadAssimpCharacter(path, options, report, progress);
}

OrientationRepair orientClosedComponentsOutward(core::Mesh& mesh)
{
    OrientationRepair result;
    const std::size_t F = mesh.faceCount();
    if (F == 0) return result;
    // Directed half-edges (a, b, face), sorted by the undirected edge: uses per edge.
    struct HalfEdge {
        core::Index lo, hi;
        bool forward;  // a < b
        std::uint32_t face;
    };
    std::vector<HalfEdge> half;
    half.reserve(mesh.faceIndices.size());
    for (std::size_t f = 0; f < F; ++f) {
        const auto idx = mesh.face(f);
        for (std::size_t k = 0; k < idx.size(); ++k) {
            const core::Index a = idx[k], b = idx[(k + 1) % idx.size()];
            half.push_back({std::min(a, b), std::max(a, b), a < b, static_cast<std::uint32_t>(f)});
        }
    }
    std::sort(half.begin(), half.end(), [](const HalfEdge& x, const HalfEdge& y) {
        return x.lo != y.lo ? x.lo < y.lo : x.hi != y.hi ? x.hi < y.hi : x.face < y.face;
    });
    // Union-find over faces sharing an edge; a face is "good" when each of its edges has
    // exactly two uses, in opposite directions, and no edge is degenerate (a == b).
    std::vector<std::uint32_t> parent(F);
    for (std::size_t f = 0; f < F; ++f) parent[f] = static_cast<std::uint32_t>(f);
    const auto find = [&](std::uint32_t x) {
        while (parent[x] != x) x = parent[x] = parent[parent[x]];
        return x;
    };
    std::vector<char> bad(F, 0);
    for (std::size_t i = 0; i < half.size();) {
        std::size_t j = i;
        while (j < half.size() && half[j].lo == half[i].lo && half[j].hi == half[i].hi) ++j;
        const bool good = j - i == 2 && half[i].lo != half[i].hi && half[i].forward != half[i + 1].forward;
        for (std::size_t k = i; k < j; ++k) {
            if (!good) bad[half[k].face] = 1;
            const std::uint32_t a = find(half[i].face), b = find(half[k].face);
            if (a != b) parent[std::max(a, b)] = std::min(a, b);
        }
        i = j;
    }
    // Per component (root = its smallest face): closed?, centroid, then signed volume.
    std::vector<std::uint32_t> root(F);
    for (std::size_t f = 0; f < F; ++f) root[f] = find(static_cast<std::uint32_t>(f));
    std::vector<char> componentBad(F, 0);
    std::vector<core::Vec3> sum(F, core::Vec3::Zero());
    std::vector<double> count(F, 0.0), volume(F, 0.0);
    for (std::size_t f = 0; f < F; ++f) {
        componentBad[root[f]] |= bad[f];
        for (const core::Index v : mesh.face(f)) {
            sum[root[f]] += mesh.vertices[v];
            count[root[f]] += 1.0;
        }
    }
    for (std::size_t f = 0; f < F; ++f) {
        const std::uint32_t r = root[f];
        if (componentBad[r]) continue;
        const core::Vec3 c = sum[r] / count[r];
        const auto idx = mesh.face(f);
        const core::Vec3 a = mesh.vertices[idx[0]] - c;
        for (std::size_t k = 1; k + 1 < idx.size(); ++k)
            volume[r] += a.dot((mesh.vertices[idx[k]] - c).cross(mesh.vertices[idx[k + 1]] - c));
    }
    for (std::size_t f = 0; f < F; ++f) {
        if (root[f] != f) continue;
        ++result.components;
        if (componentBad[f]) continue;
        ++result.closedComponents;
        result.flippedComponents += volume[f] < 0.0;
    }
    if (result.flippedComponents == 0) return result;
    for (std::size_t f = 0; f < F; ++f) {
        const std::uint32_t r = root[f];
        if (componentBad[r] || !(volume[r] < 0.0)) continue;
        std::reverse(mesh.faceIndices.begin() + mesh.faceStart[f] + 1, mesh.faceIndices.begin() + mesh.faceStart[f + 1]);
        ++result.flippedFaces;
    }
    return result;
}

namespace detail {

void finishLoadedCharacter(Character& character, const std::filesystem::path& path, const LoadOptions& options,
                           LoadReport& report, const std::vector<char>& hasBind)
{
    const std::string source = path.string();
    character.name = path.stem().string();
    // Unique, non-empty joint names: the CLI names joints by them.
    std::map<std::string, int> used;
    for (const Joint& j : character.joints) used[j.name]++;
    std::map<std::string, int> seen;
    for (std::size_t j = 0; j < character.joints.size(); ++j) {
        Joint& joint = character.joints[j];
        const std::string original = joint.name;
        if (joint.name.empty()) {
            joint.name = "joint" + std::to_string(j);
        } else if (used[joint.name] > 1 && seen[joint.name]++ > 0) {
            joint.name += "_" + std::to_string(j);
        } else {
            continue;
        }
        while (used.count(joint.name)) joint.name += "_";
        used[joint.name] = 1;
        report.warnings.push_back("joint " + std::to_string(j) + (original.empty() ? " has no name" : " repeats the name '" + original + "'") +
                                  "; named '" + joint.name + "'");
    }
    // Weights must be finite and >= 0 before normalising.
    for (std::size_t v = 0; v < character.weights.vertexCount(); ++v)
        for (const Influence& in : character.weights.influences(v))
            if (!std::isfinite(in.weight) || in.weight < 0.0)
                throw core::InputError(path, "vertex " + std::to_string(v) + " has weight " + std::to_string(in.weight) +
                                                 " (weights must be finite and >= 0)");
    validateCharacter(character, source);
    if (options.orientOutward) {
        const OrientationRepair o = orientClosedComponentsOutward(character.mesh);
        if (o.flippedComponents > 0)
            report.warnings.push_back(std::to_string(o.flippedComponents) + " of " + std::to_string(o.closedComponents) +
                                      " closed components were inside out (negative volume); their " +
                                      std::to_string(o.flippedFaces) + " faces were reversed to face outward");
    }
    report.normalisation = normaliseWeights(character.weights, options.weightTolerance);
    const WeightNormalisation& n = report.normalisation;
    if (n.offVertices > 0) {
        std::ostringstream s;
        s << n.offVertices << " of " << n.vertices << " vertices had weights not summing to 1 (max deviation "
          << n.maxDeviation << "); normalised";
        report.warnings.push_back(s.str());
    }
    if (n.unweightedVertices > 0)
        report.warnings.push_back(std::to_string(n.unweightedVertices) + " vertices have no skinning weight");
    const auto roots = rootJoints(character.joints);
    if (roots.size() > 1)
        report.warnings.push_back("the skeleton has " + std::to_string(roots.size()) +
                                  " roots; composition (seed 4.2.1) needs a single root");
    // Bind pose as rest pose: the mesh is given in the bind pose, so that is where the
    // skeleton must sit for the composition (the select values follow the weights, and
    // replace aligns joints' rest poses).
    std::size_t bindOff = 0;
    double bindErr = 0.0;
    auto& joints = character.joints;
    std::vector<Matrix4> global(joints.size());
    // A joint with a bind matrix sits where it says. A joint without one but with a bound
    // descendant sits where its first such child puts it through the file's local transform
    // (bottom-up): Testwuson's Root has no bind matrix, and placing it from its own file rest
    // pose left it 1.2 units from its children, whose bind pose differs from their rest pose.
    // Other joints follow their parent (top-down).
    const std::vector<int> order = preorder(joints);
    std::vector<char> placed(joints.size(), 0);
    for (std::size_t j = 0; j < joints.size(); ++j)
        if (!hasBind.empty() && hasBind[j]) {
            global[j] = joints[j].inverseBind.inverse();
            placed[j] = 1;
        }
    for (auto it = order.rbegin(); it != order.rend(); ++it) {
        const auto j = static_cast<std::size_t>(*it);
        if (placed[j]) continue;
        for (std::size_t c = 0; c < joints.size(); ++c)
            if (joints[c].parent == static_cast<int>(j) && placed[c]) {
                global[j] = global[c] * joints[c].localRest.inverse();
                placed[j] = 1;
                break;
            }
    }
    for (const int ji : order) {
        const auto j = static_cast<std::size_t>(ji);
        const int p = joints[j].parent;
        if (!placed[j])
            global[j] = p < 0 ? joints[j].globalRest : Matrix4(global[static_cast<std::size_t>(p)] * joints[j].localRest);
        const double e = (global[j] - joints[j].globalRest).cwiseAbs().maxCoeff();
        if (e > 1e-6 * std::max(1.0, joints[j].globalRest.cwiseAbs().maxCoeff())) ++bindOff;
        bindErr = std::max(bindErr, e);
    }
    for (const int ji : preorder(joints)) {
        const auto j = static_cast<std::size_t>(ji);
        const int p = joints[j].parent;
        joints[j].globalRest = global[j];
        joints[j].localRest = p < 0 ? global[j] : Matrix4(global[static_cast<std::size_t>(p)].inverse() * global[j]);
        if (hasBind.empty() || !hasBind[j]) joints[j].inverseBind = global[j].inverse();
    }
    if (bindOff > 0) {
        std::ostringstream s;
        s << bindOff << " joints: the file's rest pose differs from its bind pose (max matrix difference " << bindErr
          << "); the skeleton is placed in the bind pose, where the mesh is";
        report.warnings.push_back(s.str());
    }
    report.vertices = character.mesh.vertexCount();
    report.faces = character.mesh.faceCount();
    report.joints = character.joints.size();
    report.roots = roots.size();
    report.quads = report.triangles = report.otherPolygons = 0;
    for (std::size_t f = 0; f < character.mesh.faceCount(); ++f) {
        const std::size_t s = character.mesh.faceSize(f);
        if (s == 3) ++report.triangles;
        else if (s == 4) ++report.quads;
        else ++report.otherPolygons;
    }
    report.bounds = character.mesh.bounds();
}

} // namespace detail

} // namespace fresa::composer
