// SPDX-License-Identifier: GPL-3.0-or-later
// Tool library: strict JSON reading (every key known, every value typed and in range).
#include "fresa/machine/tool_library.hpp"

#include "fresa/core/error.hpp"
#include "fresa/core/io.hpp"

#include "json_reader.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <array>
#include <charconv>
#include <fstream>
#include <initializer_list>
#include <iterator>
#include <set>
#include <unistd.h>

namespace fresa::machine {

namespace {

using namespace detail;

CuttingData readCutting(const Reader& r, const json& c, const std::string& p, const Tool& t)
{
    r.keys(c, p, {"rpm", "chip_load", "stepdown", "stepover"});
    CuttingData d;
    d.rpm = r.positive(c, p, "rpm");
    d.chipLoad = r.positive(c, p, "chip_load");
    if (d.chipLoad > t.diameter / 2)
        r.fail(join(p, "chip_load"), "must not exceed diameter/2 (" + num(t.diameter / 2) + ")");
    d.stepdown = r.positive(c, p, "stepdown");
    if (d.stepdown > t.fluteLength)
        r.fail(join(p, "stepdown"), "must not exceed flute_length (" + num(t.fluteLength) + ")");
    d.stepover = r.positive(c, p, "stepover");
    if (d.stepover > 1.0) r.fail(join(p, "stepover"), "is a fraction of the diameter: must be at most 1 (got " + num(d.stepover) + ")");
    return d;
}

Tool readTool(const Reader& r, const json& j, const std::string& p)
{
    r.keys(j, p,
           {"id", "name", "type", "diameter", "flute_length", "overall_length", "stickout", "shank_diameter", "flutes",
            "holder_diameter", "holder_length", "materials"},
           {"corner_radius"});
    Tool t;
    const auto id = r.integer(j, p, "id");
    if (id < 1 || id > 9999) r.fail(join(p, "id"), "must be within [1, 9999] (got " + std::to_string(id) + ")");
    t.id = static_cast<int>(id);
    t.name = r.string(j, p, "name");
    if (t.name.empty()) r.fail(join(p, "name"), "must not be empty");
    const std::string type = r.oneOf(j, p, "type", {"flat", "ball", "bull"});
    t.type = type == "flat" ? ToolType::Flat : type == "ball" ? ToolType::Ball : ToolType::Bull;
    t.diameter = r.positive(j, p, "diameter");
    const double half = t.diameter / 2;
    switch (t.type) {
    case ToolType::Flat:
        t.cornerRadius = j.contains("corner_radius") ? r.number(j, p, "corner_radius") : 0.0;
        if (t.cornerRadius != 0.0) r.fail(join(p, "corner_radius"), "must be 0 for a flat cutter (use type \"bull\")");
        break;
    case ToolType::Ball:
        t.cornerRadius = j.contains("corner_radius") ? r.number(j, p, "corner_radius") : half;
        if (t.cornerRadius != half)
            r.fail(join(p, "corner_radius"), "must equal diameter/2 (" + num(half) + ") for a ball cutter, or be omitted");
        break;
    case ToolType::Bull:
        if (!j.contains("corner_radius")) r.fail(join(p, "corner_radius"), "missing (required for a bull cutter)");
        t.cornerRadius = r.positive(j, p, "corner_radius");
        if (!(t.cornerRadius < half))
            r.fail(join(p, "corner_radius"), "must be less than diameter/2 (" + num(half) + ")");
        break;
    }
    t.fluteLength = r.positive(j, p, "flute_length");
    t.overallLength = r.positive(j, p, "overall_length");
    if (t.fluteLength > t.overallLength)
        r.fail(join(p, "flute_length"), "must not exceed overall_length (" + num(t.overallLength) + ")");
    t.stickout = r.positive(j, p, "stickout");
    if (t.stickout < t.fluteLength)
        r.fail(join(p, "stickout"), "must be at least flute_length (" + num(t.fluteLength) + ")");
    if (t.stickout > t.overallLength)
        r.fail(join(p, "stickout"), "must not exceed overall_length (" + num(t.overallLength) + ")");
    t.shankDiameter = r.positive(j, p, "shank_diameter");
    const auto flutes = r.integer(j, p, "flutes");
    if (flutes < 1 || flutes > 8) r.fail(join(p, "flutes"), "must be within [1, 8] (got " + std::to_string(flutes) + ")");
    t.flutes = static_cast<int>(flutes);
    t.holderDiameter = r.positive(j, p, "holder_diameter");
    if (t.holderDiameter < t.shankDiameter)
        r.fail(join(p, "holder_diameter"), "must be at least shank_diameter (" + num(t.shankDiameter) + ")");
    t.holderLength = r.positive(j, p, "holder_length");

    const std::string mp = join(p, "materials");
    const json& mats = j.at("materials");
    if (!mats.is_object()) r.fail(mp, "must be an object");
    if (mats.empty()) r.fail(mp, "must list at least one material");
    // nlohmann::json objects iterate in key order, so the result does not depend on the file's order.
    for (const auto& [name, value] : mats.items()) {
        const auto& known = knownMaterials();
        if (std::find(known.begin(), known.end(), name) == known.end()) {
            std::string list;
            for (const auto& k : known) list += (list.empty() ? "" : ", ") + k;
            r.fail(join(mp, name), "unknown material (expected one of: " + list + ")");
        }
        t.cutting.push_back({name, readCutting(r, value, join(mp, name), t)});
    }
    return t;
}

} // namespace

const char* toolTypeName(ToolType type)
{
    switch (type) {
    case ToolType::Flat: return "flat";
    case ToolType::Ball: return "ball";
    case ToolType::Bull: return "bull";
    }
    return "?";
}

const std::vector<std::string>& knownMaterials()
{
    static const std::vector<std::string> names{"pvc", "hardwood", "mdf", "modelling_foam", "aluminium"};
    return names;
}

const CuttingData* Tool::cuttingFor(const std::string& material) const
{
    for (const auto& c : cutting)
        if (c.material == material) return &c.data;
    return nullptr;
}

const Tool* ToolLibrary::find(int id) const
{
    for (const auto& t : tools)
        if (t.id == id) return &t;
    return nullptr;
}

double feedRate(const Tool& tool, const CuttingData& data) { return data.rpm * tool.flutes * data.chipLoad; }

ToolLibrary loadToolLibrary(const fs::path& path)
{
    const Reader r(path);
    const json doc = r.parseFile();
    r.keys(doc, "", {"format", "version", "notes", "tools"});
    if (r.string(doc, "", "format") != "fresa-tools")
        r.fail("format", "must be \"fresa-tools\" (got \"" + doc.at("format").get<std::string>() + "\")");
    if (const auto v = r.integer(doc, "", "version"); v != 1)
        r.fail("version", "unsupported version " + std::to_string(v) + " (this Fresa reads version 1)");
    ToolLibrary lib;
    lib.notes = r.string(doc, "", "notes");
    const json& tools = doc.at("tools");
    if (!tools.is_array()) r.fail("tools", "must be an array");
    if (tools.empty()) r.fail("tools", "must hold at least one tool");
    std::set<int> ids;
    for (std::size_t i = 0; i < tools.size(); ++i) {
        const std::string p = "tools[" + std::to_string(i) + "]";
        Tool t = readTool(r, tools[i], p);
        if (!ids.insert(t.id).second) r.fail(p + ".id", "duplicate tool id " + std::to_string(t.id));
        lib.tools.push_back(std::move(t));
    }
    return lib;
}

std::string toolLibraryJson(const ToolLibrary& library)
{
    using ordered = nlohmann::ordered_json;
    ordered doc;
    doc["format"] = "fresa-tools";
    doc["version"] = 1;
    doc["notes"] = library.notes;
    ordered tools = ordered::array();
    for (const Tool& t : library.tools) {
        ordered j;
        j["id"] = t.id;
        j["name"] = t.name;
        j["type"] = toolTypeName(t.type);
        j["diameter"] = t.diameter;
        if (t.type == ToolType::Bull) j["corner_radius"] = t.cornerRadius;
        j["flute_length"] = t.fluteLength;
        j["overall_length"] = t.overallLength;
        j["stickout"] = t.stickout;
        j["shank_diameter"] = t.shankDiameter;
        j["flutes"] = t.flutes;
        j["holder_diameter"] = t.holderDiameter;
        j["holder_length"] = t.holderLength;
        ordered materials = ordered::object();
        std::vector<const MaterialCutting*> sorted;
        for (const MaterialCutting& m : t.cutting) sorted.push_back(&m);
        std::sort(sorted.begin(), sorted.end(), [](auto* a, auto* b) { return a->material < b->material; });
        for (const MaterialCutting* m : sorted)
            materials[m->material] = {{"rpm", m->data.rpm},
                                      {"chip_load", m->data.chipLoad},
                                      {"stepdown", m->data.stepdown},
                                      {"stepover", m->data.stepover}};
        j["materials"] = materials;
        tools.push_back(std::move(j));
    }
    doc["tools"] = std::move(tools);
    return doc.dump(2) + "\n";
}

void saveToolLibrary(const ToolLibrary& library, const fs::path& path)
{
    const std::string text = toolLibraryJson(library);
    // The loader is the one definition of a valid library: check the text with it first.
    fs::path check = path;
    check += ".check-" + std::to_string(::getpid());
    {
        std::ofstream out(check, std::ios::binary | std::ios::trunc);
        if (!out) throw core::OutputError(path, "cannot write beside it (" + check.string() + ")");
        out << text;
        if (!out.flush()) throw core::OutputError(path, "cannot write beside it (" + check.string() + ")");
    }
    struct Remove {
        fs::path p;
        ~Remove()
        {
            std::error_code ignored;
            fs::remove(p, ignored);
        }
    } remove{check};
    try {
        (void)loadToolLibrary(check);
    } catch (const core::InputError& e) {
        // Name the library, not the scratch file.
        std::string message = e.what();
        const std::string scratch = check.string();
        for (auto at = message.find(scratch); at != std::string::npos; at = message.find(scratch))
            message.replace(at, scratch.size(), path.string());
        throw core::InputError(message + " (the library was not saved)");
    }
    core::writeFileAtomically(path, text);
}

} // namespace fresa::machine
