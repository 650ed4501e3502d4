// `fresa compose`: remove, detach and replace on rigged characters' joints (seed chapter 4, SkinMixer).
// SPDX-License-Identifier: GPL-3.0-or-later
#include "cli/args.hpp"
#include "cli/commands.hpp"
#include "fresa/composer/character_io.hpp"
#include "fresa/composer/compose.hpp"
#include "fresa/core/io.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <filesystem>

namespace fresa::cli {

namespace {

struct ComposeCliParams {
    std::string output;
    std::string fabrication;
    std::string in;  ///< repeated; collected from the flags in order
    std::string op;  ///< repeated
    std::string place;  ///< repeated
};

const core::ParamTable<ComposeCliParams>& composeCliTable()
{
    static const core::ParamTable<ComposeCliParams> t{
        {"in", &ComposeCliParams::in,
         "an input character (glTF/GLB, FBX, X, Collada...); repeat for several; named by file stem or 0-based index"},
        {"op", &ComposeCliParams::op,
         "an operation, repeatable: remove:A:JOINT[:h], detach:A:JOINT[:h], replace:A:JOINT:B:JOINT[:h[:h_donor]] "
         "(h = hardness in (-1, 1), eq. 4.2)"},
        {"place", &ComposeCliParams::place,
         "move a replace's donor after the automatic alignment, repeatable: K:tx,ty,tz[:rx,ry,rz[:scale]] for operation "
         "K (1-based); translation in the model's unit, rotations in degrees about X, Y, Z at the joint"},
        {"output", &ComposeCliParams::output,
         "the composed character (-o OUT.glb or OUT.gltf); the quad layout goes to OUT's stem + .obj beside it"},
        {"fabrication", &ComposeCliParams::fabrication,
         "also write the closed, manifold rest-pose surface for fresa plan (.stl, .obj, .ply, .off)"},
    };
    return t;
}

std::vector<std::string> split(const std::string& s, char sep)
{
    std::vector<std::string> out(1);
    for (char c : s) {
        if (c == sep) out.emplace_back();
        else out.back() += c;
    }
    return out;
}

std::string joinRange(const std::vector<std::string>& t, std::size_t a, std::size_t b)
{
    std::string s;
    for (std::size_t i = a; i < b; ++i) s += (i > a ? ":" : "") + t[i];
    return s;
}

bool isNumber(const std::string& s)
{
    if (s.empty()) return false;
    try {
        core::parseNumber(s, "hardness");
        return true;
    } catch (const core::UsageError&) {
        return false;
    }
}

/// Input by file stem or 0-based index; -1 when none.
int findInput(const std::vector<composer::Character>& inputs, const std::string& token, bool throwIfAmbiguous)
{
    int found = -1, count = 0;
    for (std::size_t i = 0; i < inputs.size(); ++i)
        if (inputs[i].name == token) found = static_cast<int>(i), ++count;
    if (count > 1 && throwIfAmbiguous)
        throw core::UsageError("input name '" + token + "' is ambiguous (" + std::to_string(count) +
                               " inputs have that stem); name them by their 0-based index");
    if (count >= 1) return found;
    if (!token.empty() && std::all_of(token.begin(), token.end(), [](char c) { return std::isdigit(static_cast<unsigned char>(c)); })) {
        const unsigned long i = std::stoul(token);
        if (i < inputs.size()) return static_cast<int>(i);
    }
    return -1;
}

[[noreturn]] void badInput(const std::vector<composer::Character>& inputs, const std::string& token,
                           const std::string& spec)
{
    std::string names;
    for (std::size_t i = 0; i < inputs.size(); ++i)
        names += (i ? ", " : "") + std::to_string(i) + " = " + inputs[i].name;
    throw core::UsageError("--op " + spec + ": no input '" + token + "' (inputs: " + names + ")");
}

[[noreturn]] void badJoint(const composer::Character& c, const std::string& joint, const std::string& spec)
{
    std::string near;
    for (const auto& n : composer::nearestJointNames(c, joint, 5)) near += (near.empty() ? "" : ", ") + n;
    throw core::UsageError("--op " + spec + ": '" + c.name + "' has no joint '" + joint + "'; nearest: " + near +
                           " (fresa skeleton FILE lists them)");
}

/// Parses one --op. Joint names may contain ':' (Mixamo's "mixamorig:Hips"): every split of
/// the words into names is tried, and the first whose input and joint names all exist wins.
composer::ComposeOperation parseOperation(const std::string& spec, const std::vector<composer::Character>& inputs)
{
    const auto t = split(spec, ':');
    std::string kind = t[0];
    for (char& c : kind) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    composer::ComposeOperation op;
    std::string donorToken;
    if (kind == "remove") op.operation = composer::Operation::Remove;
    else if (kind == "detach") op.operation = composer::Operation::Detach;
    else if (kind == "replace") op.operation = composer::Operation::Replace;
    else
        throw core::UsageError("--op " + spec + ": unknown operation '" + t[0] + "' (remove, detach or replace)");
    const std::size_t need = op.operation == composer::Operation::Replace ? 5 : 3;
    const std::size_t maxNumbers = op.operation == composer::Operation::Replace ? 2 : 1;
    if (t.size() < need)
        throw core::UsageError("--op " + spec + ": expected " +
                               (op.operation == composer::Operation::Replace ? "replace:A:JOINT:B:JOINT[:hardness]"
                                                                              : kind + ":A:JOINT[:hardness]"));
    // Trailing numbers are hardness values, as many as allowed and not needed by names.
    auto tryParse = [&](std::size_t numbers) -> bool {
        const std::size_t end = t.size() - numbers;
        for (std::size_t k = end; k < t.size(); ++k)
            if (!isNumber(t[k])) return false;
        const int a = findInput(inputs, t[1], false);
        if (a < 0) return false;
        const auto& ca = inputs[std::size_t(a)];
        if (op.operation != composer::Operation::Replace) {
            const int j = composer::findJoint(ca, joinRange(t, 2, end));
            if (j < 0) return false;
            op.input = a, op.joint = j;
        } else {
            bool ok = false;
            for (std::size_t m = 3; m + 1 < end && !ok; ++m) {
                const int j = composer::findJoint(ca, joinRange(t, 2, m));
                const int b = findInput(inputs, t[m], false);
                if (j < 0 || b < 0) continue;
                const int k = composer::findJoint(inputs[std::size_t(b)], joinRange(t, m + 1, end));
                if (k < 0) continue;
                op.input = a, op.joint = j, op.donorInput = b, op.donorJoint = k;
                donorToken = t[m];
                ok = true;
            }
            if (!ok) return false;
        }
        if (numbers >= 1) op.hardness = core::parseNumber(t[end], "--op " + spec + " hardness");
        if (numbers >= 2) op.donorHardness = core::parseNumber(t[end + 1], "--op " + spec + " donor hardness");
        return true;
    };
    for (std::size_t numbers = std::min(maxNumbers, t.size() - need); ; --numbers) {
        if (tryParse(numbers)) {
            findInput(inputs, t[1], true);  // refuse an ambiguous stem
            if (op.operation == composer::Operation::Replace) findInput(inputs, donorToken, true);
            return op;
        }
        if (numbers == 0) break;
    }
    // No reading fits: explain the simplest one (names without ':').
    const int a = findInput(inputs, t[1], true);
    if (a < 0) badInput(inputs, t[1], spec);
    if (composer::findJoint(inputs[std::size_t(a)], t[2]) < 0) badJoint(inputs[std::size_t(a)], t[2], spec);
    if (op.operation == composer::Operation::Replace) {
        const int b = findInput(inputs, t[3], true);
        if (b < 0) badInput(inputs, t[3], spec);
        if (composer::findJoint(inputs[std::size_t(b)], t[4]) < 0) badJoint(inputs[std::size_t(b)], t[4], spec);
    }
    throw core::UsageError("--op " + spec + ": cannot read the trailing hardness values (numbers in (-1, 1))");
}

Eigen::Vector3d parseTriple(const std::string& text, const std::string& what)
{
    const auto p = split(text, ',');
    if (p.size() != 3) throw core::UsageError(what + ": expected three numbers x,y,z, got '" + text + "'");
    return {core::parseNumber(p[0], what), core::parseNumber(p[1], what), core::parseNumber(p[2], what)};
}

/// --place K:tx,ty,tz[:rx,ry,rz[:scale]] onto operation K (1-based), which must be a replace.
void applyPlacement(const std::string& spec, std::vector<composer::ComposeOperation>& ops)
{
    const auto t = split(spec, ':');
    const std::string what = "--place " + spec;
    if (t.size() < 2 || t.size() > 4) throw core::UsageError(what + ": expected K:tx,ty,tz[:rx,ry,rz[:scale]]");
    const double k = core::parseNumber(t[0], what);
    if (k != std::floor(k) || k < 1 || k > double(ops.size()))
        throw core::UsageError(what + ": no operation " + t[0] + " (there are " + std::to_string(ops.size()) + ")");
    auto& op = ops[std::size_t(k) - 1];
    if (op.operation != composer::Operation::Replace)
        throw core::UsageError(what + ": operation " + t[0] + " is not a replace");
    op.placement.translation = parseTriple(t[1], what);
    if (t.size() > 2) op.placement.rotationDegrees = parseTriple(t[2], what);
    if (t.size() > 3) op.placement.scale = core::parseNumber(t[3], what);
}

void printTimes(const char* label, const composer::StageTimes& t)
{
    std::printf("  %-44s FE %6.2f  SB %6.2f  BQ %4.2f (n/a)  WB %6.2f  | select %5.2f  total %6.2f s\n", label,
                t.fields, t.surface, t.quadrangulation, t.weights, t.selection, t.total);
}

} // namespace

const std::vector<core::ParamInfo>& composeParams()
{
    static const auto p = [] {
        auto v = composeCliTable().infos();
        for (auto&& tables : {composer::selectionParamTable().infos(), composer::blendFieldParamTable().infos(),
                              composer::stitchParamTable().infos(), composer::weightTransferParamTable().infos(),
                              composer::fabricationParamTable().infos()})
            for (const auto& i : tables) v.push_back(i);
        return v;
    }();
    return p;
}

int runCompose(const std::vector<std::string>& words, const GuiLauncher&)
{
    const ParsedArgs args = parseArgs(words, composeParams());
    if (!args.positional.empty())
        throw core::UsageError("unexpected argument '" + args.positional.front() +
                               "'; inputs are given with --in FILE (usage: fresa compose --in A --op ... -o OUT.glb)");
    ComposeCliParams cli;
    composer::ComposeParams params;
    composer::FabricationParams fab;
    std::vector<std::string> files, specs, places;
    for (const auto& [name, value] : args.flags) {
        if (name == "in") files.push_back(value);
        else if (name == "place") places.push_back(value);
        else if (name == "op") specs.push_back(value);
        else if (composeCliTable().contains(name)) composeCliTable().set(cli, name, value);
        else if (composer::selectionParamTable().contains(name)) composer::selectionParamTable().set(params.selection, name, value);
        else if (composer::blendFieldParamTable().contains(name)) composer::blendFieldParamTable().set(params.field, name, value);
        else if (composer::stitchParamTable().contains(name)) composer::stitchParamTable().set(params.stitch, name, value);
        else if (composer::weightTransferParamTable().contains(name))
            composer::weightTransferParamTable().set(params.weights, name, value);
        else if (composer::fabricationParamTable().contains(name)) composer::fabricationParamTable().set(fab, name, value);
        else throw core::UsageError("unknown option --" + name);
    }
    if (files.empty()) throw core::UsageError("give the input characters with --in FILE (one or more)");
    if (specs.empty()) throw core::UsageError("give at least one --op (remove:A:JOINT, detach:A:JOINT, replace:A:JOINT:B:JOINT)");
    if (cli.output.empty()) throw core::UsageError("give the output with -o OUT.glb (or .gltf)");
    const std::filesystem::path out = cli.output;
    std::string ext = out.extension().string();
    for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    if (ext != ".glb" && ext != ".gltf") throw core::UsageError("-o " + cli.output + ": the output must be .glb or .gltf");
    if (!cli.fabrication.empty()) {
        std::string fext = std::filesystem::path(cli.fabrication).extension().string();
        for (char& c : fext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
        if (fext != ".stl" && fext != ".obj" && fext != ".ply" && fext != ".off")
            throw core::UsageError("--fabrication " + cli.fabrication + ": use .stl, .obj, .ply or .off");
    }

    core::TerminalProgress progress;
    std::vector<composer::Character> inputs;
    for (const auto& f : files) {
        composer::LoadReport report;
        inputs.push_back(composer::loadCharacter(f, {}, &report, &progress));
        for (const auto& w : report.warnings) std::printf("%s: warning: %s\n", f.c_str(), w.c_str());
    }
    std::vector<composer::ComposeOperation> ops;
    for (const auto& s : specs) ops.push_back(parseOperation(s, inputs));
    for (const auto& p : places) applyPlacement(p, ops);

    const composer::ComposeResult result = composer::compose(inputs, ops, params, progress);
    // Everything is computed before anything is written: a failure leaves no output.
    core::Mesh fabrication;
    composer::FabricationReport fabReport;
    if (!cli.fabrication.empty()) fabrication = composer::fabricationMesh(result.character.mesh, fab, progress, &fabReport);
    const composer::SaveReport saved = composer::saveCharacterGltf(result.character, out);
    if (!cli.fabrication.empty()) core::writeMesh(fabrication, cli.fabrication);
    progress.finish();

    const auto& st = result.statistics;
    const auto& c = result.character;
    std::printf("composed %s: %zu vertices, %zu faces (%zu kept from the inputs, %zu new triangles), %zu joints\n",
                c.name.c_str(), c.mesh.vertexCount(), c.mesh.faceCount(), st.keptFaces, st.newTriangles,
                c.joints.size());
    std::printf("stage times (seed Table 4.1 columns; BQ, the quadrangulation of 4.2.5, is not implemented):\n");
    for (std::size_t k = 0; k < st.operations.size(); ++k) {
        const auto& o = st.operations[k];
        const std::string label = std::to_string(k + 1) + ". " + o.text;
        printTimes(label.c_str(), o.times);
        std::printf("     voxel %g, %zu + %zu field faces, %zu blended voxels, field memory %.1f MiB; stitched %zu "
                    "pairs, %zu unresolved\n",
                    o.field.voxelSize, o.field.fieldFaces[0], o.field.fieldFaces[1], o.field.blendedVoxels,
                    double(o.field.memoryBytes) / 1048576.0, o.stitch.pairs, o.stitch.unresolved);
    }
    printTimes("all (with placement and joining)", st.times);
    std::printf("  peak memory %.0f MiB\n", double(st.peakMemoryBytes) / 1048576.0);
    for (const auto& w : st.warnings) std::printf("warning: %s\n", w.c_str());
    for (const auto& p : saved.written) std::printf("wrote %s\n", p.string().c_str());
    std::printf("  the glTF holds triangles; the polygon (quad) layout is in %s (meshes[0].extras.fresaPolygonLayout)\n",
                (out.parent_path() / (out.stem().string() + ".obj")).string().c_str());
    if (saved.truncatedVertices > 0)
        std::printf("  %zu vertices had more than 4 influences (max dropped weight %g)\n", saved.truncatedVertices,
                    saved.maxDroppedWeight);
    if (!cli.fabrication.empty())
        std::printf("wrote %s: %zu triangles, %zu closed components, voxel %g (input: %zu components, %zu open edges)\n",
                    cli.fabrication.c_str(), fabrication.faceCount(), fabReport.components, fabReport.voxelSize,
                    fabReport.inputComponents, fabReport.inputBorderEdges);
    return Success;
}

} // namespace fresa::cli
