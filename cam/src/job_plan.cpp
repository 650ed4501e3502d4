// Fresa — what a job takes from a plan, in memory or read back from a plan folder.
// SPDX-License-Identifier: GPL-3.0-or-later
#include "fresa/cam/job.hpp"

#include "fresa/core/error.hpp"
#include "fresa/core/hash.hpp"
#include "fresa/core/io.hpp"

#include "text_files.hpp"

#include <nlohmann/json.hpp>

#include <cmath>
#include <fstream>
#include <sstream>

namespace fresa::cam {

JobPlan jobPlanFrom(const Plan& plan, const PlanParams& params, const PlanSource& source)
{
    JobPlan out;
    out.model = plan.prepared.model;
    out.model.faceAttr = {};
    out.model.vertexAttr = {};
    out.faceChart = plan.segmentation.faceChart;
    for (const Chart& c : plan.segmentation.charts) {
        JobPlan::ChartInfo info;
        info.id = c.id;
        info.travel = plan.visibility.directions[static_cast<std::size_t>(c.direction)];
        info.area = c.area;
        if (static_cast<std::size_t>(c.direction) == plan.visibility.minusAxisIndex()) info.kind = JobPlan::ChartInfo::Kind::Top;
        else if (static_cast<std::size_t>(c.direction) == plan.visibility.plusAxisIndex()) info.kind = JobPlan::ChartInfo::Kind::Bottom;
        out.charts.push_back(info);
    }
    out.axis = plan.axis.axis;
    out.stockCentre = plan.fit.centre;
    out.stock = {params.prepare.stockDiameter, params.prepare.stockLength};
    out.source = source.file;
    out.sourceSha256 = source.sha256;
    out.unreachable = plan.warnings;
    return out;
}

namespace {

core::Vec3 vec3(const nlohmann::json& j, const std::string& what, const std::filesystem::path& file)
{
    if (!j.is_array() || j.size() != 3 || !j[0].is_number() || !j[1].is_number() || !j[2].is_number())
        throw core::InputError(file, what + ": expected an array of 3 numbers");
    core::Vec3 v(j[0].get<double>(), j[1].get<double>(), j[2].get<double>());
    if (!v.allFinite()) throw core::InputError(file, what + ": not finite");
    return v;
}

} // namespace

JobPlan readJobPlan(const std::filesystem::path& planDir)
{
    const auto planFile = planDir / "plan.json";
    const auto segFile = planDir / "segmentation.ply";
    if (!std::filesystem::is_regular_file(planFile))
        throw core::InputError(planDir, "not a plan folder: plan.json is missing (run `fresa plan MODEL -o DIR` first)");
    if (!std::filesystem::is_regular_file(segFile))
        throw core::InputError(planDir, "segmentation.ply is missing from the plan folder");
    const std::string text = detail::readText(planFile);
    const nlohmann::json j = detail::parseJson(text, planFile);
    JobPlan out;
    out.planSha256 = core::sha256Hex(text);
    try {
        if (j.value("format", "") != "fresa-plan") throw core::InputError(planFile, "format is not \"fresa-plan\"");
        if (j.value("version", 0) != 1) throw core::InputError(planFile, "unsupported plan version");
        out.source = j.at("input").at("file").get<std::string>();
        out.sourceSha256 = j.at("input").at("sha256").get<std::string>();
        out.axis = vec3(j.at("axis").at("direction"), "axis.direction", planFile).normalized();
        out.stockCentre = vec3(j.at("stock").at("centre_mm"), "stock.centre_mm", planFile);
        out.stock.diameter = j.at("stock").at("diameter_mm").get<double>();
        out.stock.length = j.at("stock").at("length_mm").get<double>();
        for (const auto& c : j.at("charts")) {
            JobPlan::ChartInfo info;
            info.id = c.at("id").get<int>();
            const std::string kind = c.at("kind").get<std::string>();
            info.kind = kind == "top"      ? JobPlan::ChartInfo::Kind::Top
                        : kind == "bottom" ? JobPlan::ChartInfo::Kind::Bottom
                                           : JobPlan::ChartInfo::Kind::Side;
            info.travel = vec3(c.at("travel"), "charts[" + std::to_string(info.id) + "].travel", planFile).normalized();
            info.area = c.at("area_mm2").get<double>();
            if (info.id != static_cast<int>(out.charts.size()))
                throw core::InputError(planFile, "charts: ids are not 0, 1, 2, ... in order");
            out.charts.push_back(info);
        }
        if (j.contains("warnings"))
            for (const auto& w : j.at("warnings")) out.unreachable.push_back(w.get<std::string>());
    } catch (const nlohmann::json::exception& e) {
        throw core::InputError(planFile, std::string("missing or mistyped field: ") + e.what());
    }
    validateStock(out.stock);
    out.model = core::readMesh(segFile);
    const std::size_t faces = out.model.faceCount();
    if (out.model.faceAttr.label.size() != faces)
        throw core::InputError(segFile, "has no per-face chart labels: it is not the plan's segmentation");
    out.faceChart.assign(out.model.faceAttr.label.begin(), out.model.faceAttr.label.end());
    for (std::size_t f = 0; f < faces; ++f)
        if (out.faceChart[f] < 0 || out.faceChart[f] >= static_cast<int>(out.charts.size()))
            throw core::InputError(segFile, "face " + std::to_string(f) + " has chart label " +
                                                std::to_string(out.faceChart[f]) + ", but plan.json lists " +
                                                std::to_string(out.charts.size()) + " charts: the files do not belong together");
    const std::size_t planFaces = j.at("model").at("faces").get<std::size_t>();
    if (planFaces != faces)
        throw core::InputError(segFile, "has " + std::to_string(faces) + " faces but plan.json says " +
                                            std::to_string(planFaces) + ": the files do not belong together");
    out.model.faceAttr = {};
    out.model.vertexAttr = {};
    return out;
}

} // namespace fresa::cam
