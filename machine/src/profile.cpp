// SPDX-License-Identifier: GPL-3.0-or-later
// Machine profiles: strict JSON reading (every key known, every value typed and in range).
#include "fresa/machine/profile.hpp"

#include "fresa/core/error.hpp"

#include "json_reader.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <array>
#include <charconv>
#include <cstdlib>
#include <fstream>
#include <initializer_list>
#include <iterator>
#include <sstream>

namespace fresa::machine {

namespace {

using namespace detail;

LinearAxis readLinear(const Reader& r, const json& axes, const std::string& path, const char* key)
{
    const std::string p = join(path, key);
    const json& a = axes.at(key);
    r.keys(a, p, {"travel", "max_feed", "max_accel"});
    return LinearAxis{r.positive(a, p, "travel"), r.positive(a, p, "max_feed"), r.positive(a, p, "max_accel")};
}

} // namespace

gcode::MotionLimits motionLimits(const MachineProfile& m)
{
    gcode::MotionLimits l;
    l.maxRate = {m.x.maxFeed, m.y.maxFeed, m.z.maxFeed, m.a.maxFeed};
    l.maxAccel = {m.x.maxAccel, m.y.maxAccel, m.z.maxAccel, m.a.maxAccel};
    return l;
}

const std::vector<std::string>& knownControllers()
{
    static const std::vector<std::string> names{"uccnc", "grblhal", "grbl", "linuxcnc"};
    return names;
}

MachineProfile loadProfile(const fs::path& path)
{
    const Reader r(path);
    const json doc = r.parseFile();
    r.keys(doc, "",
           {"format", "version", "name", "description", "units", "controller", "post", "controller_tool_change",
            "axes", "spindle", "tool_change", "notes"});
    if (r.string(doc, "", "format") != "fresa-machine")
        r.fail("format", "must be \"fresa-machine\" (got \"" + doc.at("format").get<std::string>() + "\")");
    if (const auto v = r.integer(doc, "", "version"); v != 1)
        r.fail("version", "unsupported version " + std::to_string(v) + " (this Fresa reads version 1)");

    MachineProfile m;
    m.name = r.string(doc, "", "name");
    if (m.name.empty()) r.fail("name", "must not be empty");
    m.description = r.string(doc, "", "description");
    m.units = r.oneOf(doc, "", "units", {"mm"});
    m.controller = r.oneOf(doc, "", "controller", knownControllers());
    m.post = r.oneOf(doc, "", "post", knownControllers());
    m.controllerToolChange = r.boolean(doc, "", "controller_tool_change");
    m.notes = r.string(doc, "", "notes");

    const json& axes = doc.at("axes");
    r.keys(axes, "axes", {"x", "y", "z", "a"});
    m.x = readLinear(r, axes, "axes", "x");
    m.y = readLinear(r, axes, "axes", "y");
    m.z = readLinear(r, axes, "axes", "z");

    const json& a = axes.at("a");
    r.keys(a, "axes.a",
           {"about", "max_feed", "max_accel", "centre_y", "centre_height", "continuous"}, {"min_angle", "max_angle"});
    r.oneOf(a, "axes.a", "about", {"x"});
    m.a.maxFeed = r.positive(a, "axes.a", "max_feed");
    m.a.maxAccel = r.positive(a, "axes.a", "max_accel");
    m.a.centreY = r.within(a, "axes.a", "centre_y", 0.0, m.y.travel);
    m.a.centreHeight = r.positive(a, "axes.a", "centre_height");
    if (m.a.centreHeight >= m.z.travel)
        r.fail("axes.a.centre_height", "must be below the Z travel (" + num(m.z.travel) + ")");
    m.a.continuous = r.boolean(a, "axes.a", "continuous");
    if (m.a.continuous) {
        if (a.contains("min_angle") || a.contains("max_angle"))
            r.fail("axes.a", "min_angle/max_angle are only allowed when continuous is false");
    } else {
        if (!a.contains("min_angle")) r.fail("axes.a.min_angle", "missing (required when continuous is false)");
        if (!a.contains("max_angle")) r.fail("axes.a.max_angle", "missing (required when continuous is false)");
        m.a.minAngle = r.number(a, "axes.a", "min_angle");
        m.a.maxAngle = r.number(a, "axes.a", "max_angle");
        if (!(m.a.maxAngle > m.a.minAngle))
            r.fail("axes.a.max_angle", "must be greater than min_angle (" + num(m.a.minAngle) + ")");
    }

    const json& s = doc.at("spindle");
    r.keys(s, "spindle", {"min_rpm", "max_rpm", "power_w"});
    m.spindle.minRpm = r.positive(s, "spindle", "min_rpm");
    m.spindle.maxRpm = r.positive(s, "spindle", "max_rpm");
    if (!(m.spindle.maxRpm > m.spindle.minRpm))
        r.fail("spindle.max_rpm", "must be greater than min_rpm (" + num(m.spindle.minRpm) + ")");
    m.spindle.powerW = r.positive(s, "spindle", "power_w");

    const json& t = doc.at("tool_change");
    r.keys(t, "tool_change", {"x", "y", "z"});
    m.toolChange.x = r.within(t, "tool_change", "x", 0.0, m.x.travel);
    m.toolChange.y = r.within(t, "tool_change", "y", 0.0, m.y.travel);
    m.toolChange.z = r.within(t, "tool_change", "z", 0.0, m.z.travel);
    return m;
}

std::vector<std::string> listProfiles(const fs::path& machinesDir)
{
    std::vector<std::string> names;
    std::error_code ec;
    if (!fs::is_directory(machinesDir, ec)) return names;
    for (const auto& entry : fs::directory_iterator(machinesDir, ec))
        if (entry.is_regular_file() && entry.path().extension() == ".json") names.push_back(entry.path().stem().string());
    std::sort(names.begin(), names.end());
    return names;
}

MachineProfile loadProfileByName(const std::string& name, const fs::path& resourcesDir)
{
    const fs::path machines = resourcesDir / "machines";
    const auto names = listProfiles(machines);
    if (std::find(names.begin(), names.end(), name) == names.end())
        throw core::InputError("unknown machine profile \"" + name + "\" in " + machines.string() +
                               " (available: " + (names.empty() ? std::string("none") : listOf(names)) + ")");
    const fs::path file = machines / (name + ".json");
    MachineProfile m = loadProfile(file);
    if (m.name != name)
        throw core::InputError(file, "name: \"" + m.name + "\" does not match the file name \"" + name + "\"");
    return m;
}

fs::path findResourcesDir(const std::optional<std::string>& envValue, const fs::path& exePath)
{
    std::error_code ec;
    if (envValue) {
        const fs::path dir(*envValue);
        if (!fs::is_directory(dir, ec))
            throw core::InputError("FRESA_RESOURCES=" + *envValue + ": not a directory");
        return dir;
    }
    const fs::path exeDir = exePath.parent_path();
    const std::array<fs::path, 2> candidates{exeDir / ".." / ".." / "resources",
                                             exeDir / ".." / "share" / "fresa" / "resources"};
    std::string tried;
    for (const auto& c : candidates) {
        if (fs::is_directory(c / "machines", ec)) return c.lexically_normal();
        tried += (tried.empty() ? "" : ", ") + c.lexically_normal().string();
    }
    throw core::InputError("cannot find Fresa's resources directory (tried " + tried +
                           "); set FRESA_RESOURCES to the folder holding machines/ and tools/");
}

fs::path resourcesDir()
{
    std::optional<std::string> env;
    if (const char* v = std::getenv("FRESA_RESOURCES"); v != nullptr && *v != '\0') env = v;
    std::error_code ec;
    const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
    return findResourcesDir(env, ec ? fs::path() : exe);
}

} // namespace fresa::machine
