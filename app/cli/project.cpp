// SPDX-License-Identifier: GPL-3.0-or-later
#include "cli/project.hpp"

#include "fresa/core/error.hpp"
#include "fresa/core/io.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <fstream>
#include <sstream>

namespace fresa::app {
namespace {

namespace fs = std::filesystem;
using nlohmann::ordered_json;

const char* const formatName = "fresa-project";

/// `target` relative to `base` when it is below base or beside it (no more than one "..");
/// else absolute. Always with '/'.
std::string portablePath(const fs::path& target, const fs::path& base)
{
    const fs::path absolute = fs::absolute(target).lexically_normal();
    const fs::path relative = absolute.lexically_relative(fs::absolute(base).lexically_normal());
    if (!relative.empty()) {
        int ups = 0;
        for (const fs::path& part : relative)
            if (part == "..") ++ups;
        if (ups <= 1) return relative.generic_string();
    }
    return absolute.generic_string();
}

ordered_json parameters(const std::map<std::string, std::string>& values)
{
    ordered_json out = ordered_json::object();
    for (const auto& [name, value] : values) out[name] = value;  // std::map: sorted, stable
    return out;
}

class Reader {
public:
    explicit Reader(fs::path file) : file_(std::move(file)) {}

    [[noreturn]] void fail(const std::string& what) const { throw core::InputError(file_, what); }

    const nlohmann::json& member(const nlohmann::json& object, const char* key, const std::string& where) const
    {
        const auto found = object.find(key);
        if (found == object.end()) fail("missing field \"" + where + key + "\"");
        return *found;
    }
    std::string text(const nlohmann::json& object, const char* key, const std::string& where, bool required = true) const
    {
        const auto found = object.find(key);
        if (found == object.end()) {
            if (required) fail("missing field \"" + where + key + "\"");
            return {};
        }
        if (!found->is_string()) fail("field \"" + where + key + "\" must be text");
        return found->get<std::string>();
    }
    bool flag(const nlohmann::json& object, const char* key, const std::string& where) const
    {
        const auto found = object.find(key);
        if (found == object.end()) return false;
        if (!found->is_boolean()) fail("field \"" + where + key + "\" must be true or false");
        return found->get<bool>();
    }
    std::map<std::string, std::string> values(const nlohmann::json& object, const char* key, const std::string& where) const
    {
        std::map<std::string, std::string> out;
        const auto found = object.find(key);
        if (found == object.end()) return out;
        if (!found->is_object()) fail("field \"" + where + key + "\" must be an object of parameter values");
        for (const auto& [name, value] : found->items()) {
            if (!value.is_string())
                fail("parameter \"" + where + key + "." + name + "\" must be text (e.g. \"72\"), not " +
                     std::string(value.type_name()));
            out[name] = value.get<std::string>();
        }
        return out;
    }
    const nlohmann::json& object(const nlohmann::json& parent, const char* key, const std::string& where) const
    {
        const nlohmann::json& v = member(parent, key, where);
        if (!v.is_object()) fail("field \"" + where + key + "\" must be an object");
        return v;
    }

private:
    fs::path file_;
};

} // namespace

fs::path projectResultsDir(const fs::path& projectFile)
{
    fs::path dir = fs::absolute(projectFile).lexically_normal();
    dir += ".d";
    return dir;
}

std::string projectJson(const Project& project, const fs::path& projectFile)
{
    const fs::path base = fs::absolute(projectFile).lexically_normal().parent_path();
    ordered_json j;
    j["format"] = formatName;
    j["version"] = projectVersion;
    j["model"] = {{"path", project.model.empty() ? std::string() : portablePath(project.model, base)},
                  {"sha256", project.modelSha256},
                  {"units", project.units}};
    j["plan"] = {{"parameters", parameters(project.planParameters)}};
    j["toolpaths"] = {{"machine", project.machine}, {"post", project.post}, {"parameters", parameters(project.jobParameters)}};
    j["workspace"] = project.workspace;
    j["results"] = {{"folder", portablePath(projectResultsDir(projectFile), base)},
                    {"plan", project.hasPlan},
                    {"job", project.hasJob},
                    {"plan_parameters", parameters(project.resultPlanParameters)},
                    {"machine", project.resultMachine},
                    {"post", project.resultPost},
                    {"job_parameters", parameters(project.resultJobParameters)},
                    {"plan_fingerprint", project.planFingerprint},
                    {"job_fingerprint", project.jobFingerprint},
                    {"verify", project.hasVerify},
                    {"verify_fingerprint", project.verifyFingerprint}};
    return j.dump(2) + "\n";
}

Project parseProject(const std::string& text, const fs::path& projectFile)
{
    const Reader r(projectFile);
    nlohmann::json j;
    try {
        j = nlohmann::json::parse(text);
    } catch (const nlohmann::json::parse_error& e) {
        // e.byte is the 1-based offset of the error: name the line as well.
        const std::size_t at = std::min<std::size_t>(e.byte, text.size());
        const auto line = 1 + std::count(text.begin(), text.begin() + static_cast<std::ptrdiff_t>(at > 0 ? at - 1 : 0), '\n');
        throw core::InputError(projectFile, line, "not a valid project file (broken JSON): " + std::string(e.what()));
    }
    if (!j.is_object()) r.fail("not a Fresa project (expected a JSON object)");
    if (r.text(j, "format", "", false) != formatName) r.fail("not a Fresa project (\"format\" is not \"fresa-project\")");
    const nlohmann::json& version = r.member(j, "version", "");
    if (!version.is_number_integer()) r.fail("field \"version\" must be a whole number");
    const auto v = version.get<long long>();
    if (v > projectVersion)
        r.fail("made by a newer Fresa (project version " + std::to_string(v) + "; this Fresa reads up to version " +
               std::to_string(projectVersion) + ")");
    if (v < 1) r.fail("field \"version\" must be 1 or more, not " + std::to_string(v));

    const fs::path base = fs::absolute(projectFile).lexically_normal().parent_path();
    Project p;
    const nlohmann::json& model = r.object(j, "model", "");
    const std::string modelPath = r.text(model, "path", "model.");
    if (modelPath.empty()) r.fail("field \"model.path\" is empty: the project names no model");
    p.model = (base / fs::path(modelPath)).lexically_normal();
    if (fs::path(modelPath).is_absolute()) p.model = fs::path(modelPath).lexically_normal();
    p.modelSha256 = r.text(model, "sha256", "model.", false);
    p.units = r.text(model, "units", "model.", false);
    if (!p.units.empty()) {
        bool known = false;
        for (const core::Unit u : {core::Unit::Micron, core::Unit::Millimetre, core::Unit::Centimetre, core::Unit::Metre,
                                   core::Unit::Inch, core::Unit::Foot})
            known = known || p.units == core::unitName(u);
        if (!known) r.fail("field \"model.units\" is not a unit (mm, cm, m, inch, micron, foot): \"" + p.units + "\"");
    }
    if (const auto plan = j.find("plan"); plan != j.end()) {
        if (!plan->is_object()) r.fail("field \"plan\" must be an object");
        p.planParameters = r.values(*plan, "parameters", "plan.");
    }
    if (const auto tp = j.find("toolpaths"); tp != j.end()) {
        if (!tp->is_object()) r.fail("field \"toolpaths\" must be an object");
        p.machine = r.text(*tp, "machine", "toolpaths.", false);
        p.post = r.text(*tp, "post", "toolpaths.", false);
        p.jobParameters = r.values(*tp, "parameters", "toolpaths.");
    }
    p.workspace = r.text(j, "workspace", "", false);
    if (const auto results = j.find("results"); results != j.end()) {
        if (!results->is_object()) r.fail("field \"results\" must be an object");
        p.hasPlan = r.flag(*results, "plan", "results.");
        p.hasJob = r.flag(*results, "job", "results.");
        p.resultPlanParameters = r.values(*results, "plan_parameters", "results.");
        p.resultMachine = r.text(*results, "machine", "results.", false);
        p.resultPost = r.text(*results, "post", "results.", false);
        p.resultJobParameters = r.values(*results, "job_parameters", "results.");
        p.planFingerprint = r.text(*results, "plan_fingerprint", "results.", false);
        p.jobFingerprint = r.text(*results, "job_fingerprint", "results.", false);
        p.hasVerify = r.flag(*results, "verify", "results.");
        p.verifyFingerprint = r.text(*results, "verify_fingerprint", "results.", false);
        if (p.hasVerify && !p.hasJob) r.fail("field \"results.verify\" is true but \"results.job\" is not: a verification needs its job");
        if (p.hasJob && !p.hasPlan) r.fail("field \"results.job\" is true but \"results.plan\" is not: a job needs its plan");
    }
    return p;
}

Project readProject(const fs::path& projectFile)
{
    std::ifstream in(projectFile, std::ios::binary);
    if (!in) throw core::InputError(projectFile, "cannot open the project file");
    std::ostringstream text;
    text << in.rdbuf();
    if (in.bad()) throw core::InputError(projectFile, "cannot read the project file");
    return parseProject(text.str(), projectFile);
}

void writeProject(const Project& project, const fs::path& projectFile)
{
    core::writeFileAtomically(projectFile, projectJson(project, projectFile));
}

} // namespace fresa::app
