// SPDX-License-Identifier: GPL-3.0-or-later
// Tool library: the shipped file loads; broken variants fail with the JSON path; feeds.
#include "fresa/machine/profile.hpp"
#include "fresa/machine/tool_library.hpp"

#include "fresa/core/error.hpp"

#include "test_support.hpp"

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include <fstream>
#include <functional>

using namespace fresa::machine;
using fresa::test::TempDir;
using nlohmann::json;
namespace fs = std::filesystem;

namespace {

fs::path shippedTools() { return fresa::test::sourceDir() / "resources" / "tools" / "tools.json"; }

json shippedJson()
{
    std::ifstream in(shippedTools());
    return json::parse(in);
}

std::string loadError(const fs::path& p)
{
    try {
        loadToolLibrary(p);
    } catch (const fresa::core::InputError& e) {
        return e.what();
    }
    return "(no error)";
}

} // namespace

TEST(ToolLibrary, ShippedLibraryLoads)
{
    const ToolLibrary lib = loadToolLibrary(shippedTools());
    ASSERT_EQ(lib.tools.size(), 5u);
    EXPECT_FALSE(lib.notes.empty());
    struct Expect { ToolType type; double d, r; };
    const std::vector<Expect> expected{{ToolType::Flat, 3, 0},   {ToolType::Flat, 6, 0}, {ToolType::Ball, 1, 0.5},
                                       {ToolType::Ball, 2, 1}, {ToolType::Bull, 3, 0.5}};
    for (std::size_t i = 0; i < expected.size(); ++i) {
        const Tool& t = lib.tools[i];
        EXPECT_EQ(t.type, expected[i].type) << i;
        EXPECT_EQ(t.diameter, expected[i].d) << i;
        EXPECT_EQ(t.cornerRadius, expected[i].r) << i;
        EXPECT_EQ(t.flutes, 2) << i;
        EXPECT_LE(t.fluteLength, t.overallLength);
        ASSERT_EQ(t.cutting.size(), knownMaterials().size()) << t.name;
        for (const auto& m : knownMaterials()) EXPECT_NE(t.cuttingFor(m), nullptr) << t.name << " " << m;
    }
    EXPECT_EQ(lib.find(3)->name, "Ball 1 mm 2-flute (finishing)");
    EXPECT_EQ(lib.find(42), nullptr);
    EXPECT_EQ(lib.tools[0].cuttingFor("steel"), nullptr);
}

TEST(ToolLibrary, ShippedSpeedsFitTheStepcraftSpindleAndFeeds)
{
    const ToolLibrary lib = loadToolLibrary(shippedTools());
    const MachineProfile m = loadProfileByName("stepcraft-2840-4th-axis", fresa::test::sourceDir() / "resources");
    for (const Tool& t : lib.tools)
        for (const auto& c : t.cutting) {
            EXPECT_GE(c.data.rpm, m.spindle.minRpm) << t.name << " " << c.material;
            EXPECT_LE(c.data.rpm, m.spindle.maxRpm) << t.name << " " << c.material;
            EXPECT_LE(feedRate(t, c.data), m.x.maxFeed) << t.name << " " << c.material;
        }
}

TEST(ToolLibrary, FeedIsRpmTimesFlutesTimesChipLoad)
{
    const ToolLibrary lib = loadToolLibrary(shippedTools());
    const Tool& flat3 = *lib.find(1);
    EXPECT_DOUBLE_EQ(feedRate(flat3, *flat3.cuttingFor("pvc")), 16000.0 * 2 * 0.03); // 960 mm/min
    Tool t;
    t.flutes = 3;
    CuttingData d;
    d.rpm = 10000;
    d.chipLoad = 0.02;
    EXPECT_DOUBLE_EQ(feedRate(t, d), 600.0);
}

TEST(ToolLibrary, LoadingIsDeterministic)
{
    const ToolLibrary a = loadToolLibrary(shippedTools()), b = loadToolLibrary(shippedTools());
    ASSERT_EQ(a.tools.size(), b.tools.size());
    for (std::size_t i = 0; i < a.tools.size(); ++i) {
        ASSERT_EQ(a.tools[i].cutting.size(), b.tools[i].cutting.size());
        for (std::size_t k = 0; k < a.tools[i].cutting.size(); ++k) {
            EXPECT_EQ(a.tools[i].cutting[k].material, b.tools[i].cutting[k].material);
            EXPECT_EQ(feedRate(a.tools[i], a.tools[i].cutting[k].data), feedRate(b.tools[i], b.tools[i].cutting[k].data));
        }
    }
}

TEST(ToolLibrary, BrokenVariantsNameTheJsonPath)
{
    struct Case {
        const char* what;
        std::function<void(json&)> mutate;
        const char* expected;
    };
    const std::vector<Case> cases{
        {"bull radius too big", [](json& j) { j["tools"][4]["corner_radius"] = 1.5; },
         "tools[4].corner_radius: must be less than diameter/2 (1.5)"},
        {"bull without radius", [](json& j) { j["tools"][4].erase("corner_radius"); },
         "tools[4].corner_radius: missing (required for a bull cutter)"},
        {"ball radius mismatch", [](json& j) { j["tools"][2]["corner_radius"] = 0.3; },
         "tools[2].corner_radius: must equal diameter/2 (0.5)"},
        {"flat with radius", [](json& j) { j["tools"][0]["corner_radius"] = 0.2; },
         "tools[0].corner_radius: must be 0 for a flat cutter"},
        {"flutes longer than tool", [](json& j) { j["tools"][1]["flute_length"] = 60; },
         "tools[1].flute_length: must not exceed overall_length (50)"},
        {"unknown material", [](json& j) { j["tools"][0]["materials"]["steel"] = j["tools"][0]["materials"]["pvc"]; },
         "tools[0].materials.steel: unknown material"},
        {"typo in cutting data", [](json& j) { j["tools"][3]["materials"]["mdf"]["chipload"] = 0.02; },
         "tools[3].materials.mdf.chipload: unknown key"},
        {"negative rpm", [](json& j) { j["tools"][3]["materials"]["pvc"]["rpm"] = -1; },
         "tools[3].materials.pvc.rpm: must be greater than 0 (got -1)"},
        {"stepover percent", [](json& j) { j["tools"][0]["materials"]["hardwood"]["stepover"] = 40; },
         "tools[0].materials.hardwood.stepover: is a fraction of the diameter"},
        {"stepdown beyond flutes", [](json& j) { j["tools"][2]["materials"]["modelling_foam"]["stepdown"] = 5; },
         "tools[2].materials.modelling_foam.stepdown: must not exceed flute_length (3)"},
        {"unknown type", [](json& j) { j["tools"][0]["type"] = "vbit"; }, "tools[0].type: unknown value \"vbit\""},
        {"duplicate id", [](json& j) { j["tools"][1]["id"] = 1; }, "tools[1].id: duplicate tool id 1"},
        {"fractional flutes", [](json& j) { j["tools"][0]["flutes"] = 2.5; }, "tools[0].flutes: must be an integer"},
        {"holder thinner than shank", [](json& j) { j["tools"][1]["holder_diameter"] = 4; },
         "tools[1].holder_diameter: must be at least shank_diameter (6)"},
        {"missing diameter", [](json& j) { j["tools"][0].erase("diameter"); }, "tools[0].diameter: missing"},
        {"tools not array", [](json& j) { j["tools"] = json::object(); }, "tools: must be an array"},
        {"wrong format", [](json& j) { j["format"] = "fresa-machine"; }, "format: must be \"fresa-tools\""},
        {"stickout below flutes", [](json& j) { j["tools"][0]["stickout"] = 5; },
         "tools[0].stickout: must be at least flute_length (12)"},
    };
    TempDir dir;
    const fs::path file = dir / "tools.json";
    for (const auto& c : cases) {
        json j = shippedJson();
        c.mutate(j);
        std::ofstream(file, std::ios::binary) << j.dump(2);
        const std::string msg = loadError(file);
        EXPECT_NE(msg.find(c.expected), std::string::npos) << c.what << ": got \"" << msg << "\"";
        EXPECT_EQ(msg.rfind(file.string() + ": ", 0), 0u) << c.what << ": " << msg;
    }
}

TEST(ToolLibrary, SyntaxErrorAndMissingFile)
{
    TempDir dir;
    const fs::path file = dir / "t.json";
    std::ofstream(file, std::ios::binary) << "{\"format\": \"fresa-tools\",\n\"tools\": [ {\"id\": 1 ]\n}";
    const std::string msg = loadError(file);
    EXPECT_NE(msg.find("t.json: line 2: column 21: invalid JSON"), std::string::npos) << msg;
    EXPECT_NE(loadError(dir / "absent.json").find("cannot open the file"), std::string::npos);
}

namespace {

bool sameTool(const Tool& a, const Tool& b)
{
    if (a.id != b.id || a.name != b.name || a.type != b.type || a.diameter != b.diameter ||
        a.cornerRadius != b.cornerRadius || a.fluteLength != b.fluteLength || a.overallLength != b.overallLength ||
        a.stickout != b.stickout || a.shankDiameter != b.shankDiameter || a.flutes != b.flutes ||
        a.holderDiameter != b.holderDiameter || a.holderLength != b.holderLength || a.cutting.size() != b.cutting.size())
        return false;
    for (std::size_t i = 0; i < a.cutting.size(); ++i) {
        const auto &x = a.cutting[i], &y = b.cutting[i];
        if (x.material != y.material || x.data.rpm != y.data.rpm || x.data.chipLoad != y.data.chipLoad ||
            x.data.stepdown != y.data.stepdown || x.data.stepover != y.data.stepover)
            return false;
    }
    return true;
}

} // namespace

TEST(ToolLibrary, SavedLibraryLoadsBackEqualAndSavingIsStable)
{
    const ToolLibrary shipped = loadToolLibrary(shippedTools());
    TempDir dir;
    const fs::path file = dir / "tools.json";
    saveToolLibrary(shipped, file);
    const ToolLibrary back = loadToolLibrary(file);
    ASSERT_EQ(back.tools.size(), shipped.tools.size());
    for (std::size_t i = 0; i < back.tools.size(); ++i) EXPECT_TRUE(sameTool(back.tools[i], shipped.tools[i])) << i;
    EXPECT_EQ(back.notes, shipped.notes);
    EXPECT_EQ(toolLibraryJson(back), toolLibraryJson(shipped));
    // An edit survives the round trip, a bull keeps its corner radius.
    ToolLibrary edited = shipped;
    edited.tools[0].diameter = 3.175;
    edited.tools[0].shankDiameter = 3.175;
    Tool bull = edited.tools[0];
    bull.id = 77;
    bull.name = "Bull 3.175 r0.5";
    bull.type = ToolType::Bull;
    bull.cornerRadius = 0.5;
    edited.tools.push_back(bull);
    saveToolLibrary(edited, file);
    const ToolLibrary again = loadToolLibrary(file);
    EXPECT_EQ(again.tools[0].diameter, 3.175);
    ASSERT_NE(again.find(77), nullptr);
    EXPECT_TRUE(sameTool(*again.find(77), bull));
}

TEST(ToolLibrary, ALibraryTheLoaderWouldRefuseIsNeverWritten)
{
    const ToolLibrary shipped = loadToolLibrary(shippedTools());
    TempDir dir;
    const fs::path file = dir / "tools.json";
    saveToolLibrary(shipped, file);
    const std::string before = [&] {
        std::ifstream in(file, std::ios::binary);
        return std::string(std::istreambuf_iterator<char>(in), {});
    }();
    ToolLibrary bad = shipped;
    bad.tools[1].id = bad.tools[0].id;  // duplicate id
    try {
        saveToolLibrary(bad, file);
        ADD_FAILURE() << "no error";
    } catch (const fresa::core::InputError& e) {
        const std::string m = e.what();
        EXPECT_NE(m.find("duplicate tool id"), std::string::npos) << m;
        EXPECT_NE(m.find(file.string()), std::string::npos) << m;   // names the library
        EXPECT_EQ(m.find(".check-"), std::string::npos) << m;        // not the scratch file
        EXPECT_NE(m.find("not saved"), std::string::npos) << m;
    }
    bad = shipped;
    bad.tools[0].cutting[0].data.chipLoad = 10;  // beyond diameter/2
    EXPECT_THROW(saveToolLibrary(bad, file), fresa::core::InputError);
    const std::string after = [&] {
        std::ifstream in(file, std::ios::binary);
        return std::string(std::istreambuf_iterator<char>(in), {});
    }();
    EXPECT_EQ(after, before);
    std::size_t entries = 0;
    for ([[maybe_unused]] const auto& e : fs::directory_iterator(dir.path())) ++entries;
    EXPECT_EQ(entries, 1u);  // no scratch or temporary file left
}
