// Tests of readVerifyReport: a verification written by writeVerifyReport reads back with every figure, finding and the deviation.
// SPDX-License-Identifier: GPL-3.0-or-later
#include "fresa/cam/verify.hpp"

#include "fresa/core/error.hpp"
#include "fresa/core/io.hpp"

#include "test_shapes.hpp"
#include "test_support.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <fstream>
#include <iterator>

namespace fresa::cam {
namespace {

namespace fs = std::filesystem;

std::string slurp(const fs::path& p)
{
    std::ifstream f(p, std::ios::binary);
    return std::string((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
}

void spit(const fs::path& p, const std::string& text)
{
    std::ofstream f(p, std::ios::binary);
    f << text;
}

/// A verification of a 10 x 8 x 6 mm box with figures that are not the defaults.
struct Written {
    VerifyInput input;
    VerifyParams params;
    VerifyResult result;
};

Written sample()
{
    Written w;
    w.input.stockDiameter = 20;
    w.input.stockLength = 30;
    w.input.model = test::boxMesh(core::Vec3(5, -4, -3), core::Vec3(15, 4, 3));
    w.input.modelFile = "box.stl";
    w.input.machineName = "stepcraft-2840-4th-axis";
    w.params.resolution = 0.25;
    w.params.tolerance = 0.15;
    w.params.imageSize = 64;
    VerifyResult& r = w.result;
    r.passed = false;
    r.moves = 1234;
    r.stockVolume = 9424.777961;
    r.finalVolume = 480.5;
    r.memoryBytes = 123456;
    r.programs.resize(2);
    r.programs[0].program = "01-side-a000.nc";
    r.programs[0].moves = 1000;
    r.programs[0].removedVolume = 8000.25;
    r.programs[1].program = "02-end-first.nc";
    r.programs[1].moves = 234;
    r.programs[1].removedVolume = 944.027961;
    r.surfaceArea = 376;
    r.withinArea = 300.5;
    r.withinShare = 79.920213;
    r.reachableWithinShare = 81.25;
    r.gougeArea = 1.5;
    r.leftoverArea = 74;
    r.declaredUnreachable = 6;
    r.maxGouge = 0.031;
    r.maxGougeAt = core::Vec3(5, 1.25, -3);
    r.maxLeftover = 0.75;
    r.reachByFaces = true;
    r.reachableArea = 370;
    r.reachableWithinArea = 300.5;
    r.declaredLeftoverArea = 5.5;
    r.realLeftoverArea = 68.5;
    r.histogramEdges = {-0.15, 0.0, 0.15};
    r.histogramArea = {1.5, 100, 200.5, 74};
    const auto region = [](int setup, const char* name, double area, double declared, const core::Vec3& at, double dev) {
        LeftoverRegion l;
        l.setup = setup;
        l.name = name;
        l.area = area;
        l.declaredUnreachable = declared;
        l.centroid = at;
        l.maxDeviation = dev;
        l.realArea = area - declared;
        return l;
    };
    r.leftover = {region(1, "side-a000", 70, 4, core::Vec3(10, 0, 3), 0.75), region(2, "end-first", 4, 2, core::Vec3(5, 0, 0), 0.5)};
    r.findingCounts = {0, 0, 3, 0, 0, 0, 1};
    VerifyFinding holder;
    holder.kind = VerifyFinding::Kind::HolderContact;
    holder.setup = 1;
    holder.program = "01-side-a000.nc";
    holder.line = 42;
    holder.message = "holder touches the stock";
    holder.volume = 0.0125;
    holder.where = core::Vec3(12, 0, 9.5);
    holder.hasWhere = true;
    VerifyFinding error;
    error.kind = VerifyFinding::Kind::ProgramError;
    error.setup = 2;
    error.program = "02-end-first.nc";
    error.line = 7;
    error.message = "unknown word Q";
    r.findings = {holder, error};
    r.notes = {"the machine's travel was not checked"};
    r.deviation.resize(w.input.model.vertexCount());
    for (std::size_t v = 0; v < r.deviation.size(); ++v) r.deviation[v] = 0.01 * static_cast<double>(v) - 0.03;
    r.simulated = test::boxMesh(core::Vec3(5, -4, -3), core::Vec3(15, 4, 3.5));
    return w;
}

TEST(VerifyReport, ReadsBackWhatWasWritten)
{
    test::TempDir tmp;
    const Written w = sample();
    writeVerifyReport(w.input, w.params, w.result, tmp / "v");
    const VerifyReport back = readVerifyReport(tmp / "v");
    const VerifyResult& a = w.result;
    const VerifyResult& b = back.result;
    EXPECT_EQ(back.model, "box.stl");
    EXPECT_EQ(back.machine, "stepcraft-2840-4th-axis");
    EXPECT_EQ(back.params.resolution, 0.25);
    EXPECT_EQ(back.params.tolerance, 0.15);
    EXPECT_EQ(back.params.imageSize, 64);
    EXPECT_EQ(back.params.maxGouge, VerifyParams{}.maxGouge);
    EXPECT_EQ(b.passed, a.passed);
    EXPECT_EQ(b.moves, a.moves);
    EXPECT_DOUBLE_EQ(b.stockVolume, a.stockVolume);
    EXPECT_DOUBLE_EQ(b.finalVolume, a.finalVolume);
    EXPECT_EQ(b.memoryBytes, a.memoryBytes);
    ASSERT_EQ(b.programs.size(), 2u);
    EXPECT_EQ(b.programs[1].program, "02-end-first.nc");
    EXPECT_EQ(b.programs[1].moves, 234u);
    EXPECT_DOUBLE_EQ(b.programs[0].removedVolume, 8000.25);
    EXPECT_DOUBLE_EQ(b.withinShare, a.withinShare);
    EXPECT_DOUBLE_EQ(b.reachableWithinShare, a.reachableWithinShare);
    EXPECT_DOUBLE_EQ(b.leftoverArea, a.leftoverArea);
    EXPECT_DOUBLE_EQ(b.declaredUnreachable, a.declaredUnreachable);
    EXPECT_DOUBLE_EQ(b.maxGouge, a.maxGouge);
    EXPECT_EQ(b.maxGougeAt, a.maxGougeAt);
    EXPECT_DOUBLE_EQ(b.maxLeftover, a.maxLeftover);
    EXPECT_TRUE(b.reachByFaces);
    EXPECT_DOUBLE_EQ(b.reachableArea, 370);
    EXPECT_DOUBLE_EQ(b.reachableWithinArea, 300.5);
    EXPECT_DOUBLE_EQ(b.declaredLeftoverArea, 5.5);
    EXPECT_DOUBLE_EQ(b.realLeftoverArea, 68.5);
    EXPECT_DOUBLE_EQ(b.leftover[0].realArea, 66);
    EXPECT_EQ(b.histogramEdges, a.histogramEdges);
    EXPECT_EQ(b.histogramArea, a.histogramArea);
    ASSERT_EQ(b.leftover.size(), 2u);
    EXPECT_EQ(b.leftover[0].name, "side-a000");
    EXPECT_EQ(b.leftover[1].centroid, a.leftover[1].centroid);
    EXPECT_DOUBLE_EQ(b.leftover[1].declaredUnreachable, 2);
    EXPECT_EQ(b.findingCounts, a.findingCounts);
    ASSERT_EQ(b.findings.size(), 2u);
    EXPECT_EQ(b.findings[0].kind, VerifyFinding::Kind::HolderContact);
    EXPECT_EQ(b.findings[0].line, 42);
    EXPECT_TRUE(b.findings[0].hasWhere);
    EXPECT_EQ(b.findings[0].where, a.findings[0].where);
    EXPECT_DOUBLE_EQ(b.findings[0].volume, 0.0125);
    EXPECT_EQ(b.findings[1].kind, VerifyFinding::Kind::ProgramError);
    EXPECT_FALSE(b.findings[1].hasWhere);
    EXPECT_EQ(b.findings[1].message, "unknown word Q");
    EXPECT_EQ(b.notes, a.notes);
    // The deviation comes back bit for bit (PLY doubles), on the model's vertices.
    EXPECT_EQ(b.deviation, a.deviation);
    std::size_t triangles = 0;  // STL fans the box's quads
    for (std::size_t f = 0; f < a.simulated.faceCount(); ++f) triangles += a.simulated.faceSize(f) - 2;
    EXPECT_EQ(b.simulated.faceCount(), triangles);
    // STL keeps the triangles (float coordinates; corners merged in file order).
    const auto sorted = [](std::vector<core::Vec3> v) {
        std::sort(v.begin(), v.end(), [](const core::Vec3& p, const core::Vec3& q) {
            return std::lexicographical_compare(p.data(), p.data() + 3, q.data(), q.data() + 3);
        });
        return v;
    };
    EXPECT_EQ(sorted(b.simulated.vertices), sorted(a.simulated.vertices));
    // And the deviation file is the model itself: other viewers colour it.
    const core::Mesh dev = core::readMesh(tmp / "v" / "deviation.ply");
    EXPECT_EQ(dev.vertices, w.input.model.vertices);
    EXPECT_EQ(dev.faceCount(), w.input.model.faceCount());
}

TEST(VerifyReport, AnOlderFolderWithoutTheDeviationFileReads)
{
    test::TempDir tmp;
    const Written w = sample();
    writeVerifyReport(w.input, w.params, w.result, tmp / "v");
    fs::remove(tmp / "v" / "deviation.ply");
    const VerifyReport back = readVerifyReport(tmp / "v");
    EXPECT_TRUE(back.result.deviation.empty());
    EXPECT_EQ(back.result.findings.size(), 2u);
}

TEST(VerifyReport, BadFoldersAreRefusedWithTheFileAndTheField)
{
    test::TempDir tmp;
    const Written w = sample();
    writeVerifyReport(w.input, w.params, w.result, tmp / "v");
    const std::string good = slurp(tmp / "v" / "verify.json");
    const auto expectError = [&](const std::string& text, const std::string& needle) {
        spit(tmp / "v" / "verify.json", text);
        try {
            (void)readVerifyReport(tmp / "v");
            ADD_FAILURE() << "accepted; expected an error with '" << needle << "'";
        } catch (const core::InputError& e) {
            const std::string what = e.what();
            EXPECT_NE(what.find("verify.json"), std::string::npos) << what;
            EXPECT_NE(what.find(needle), std::string::npos) << what;
        }
    };
    const auto replaced = [&](const std::string& from, const std::string& to) {
        std::string s = good;
        const auto at = s.find(from);
        EXPECT_NE(at, std::string::npos) << from;
        return s.replace(at, from.size(), to);
    };
    expectError("{ not json", "not valid JSON");
    expectError(replaced("\"fresa-verify\"", "\"fresa-job\""), "not a Fresa verification");
    expectError(replaced("\"version\": 1", "\"version\": 2"), "newer Fresa");
    expectError(replaced("\"max_gouge_mm\": 0.031", "\"max_gouge_mm\": \"deep\""), "deviation.max_gouge_mm");
    expectError(replaced("\"kind\": \"holder-contact\"", "\"kind\": \"bump\""), "unknown finding kind");
    expectError(replaced("\"resolution\": \"0.25\"", "\"resolution\": \"-1\""), "parameters.resolution");
    spit(tmp / "v" / "verify.json", good);
    EXPECT_NO_THROW((void)readVerifyReport(tmp / "v"));
    EXPECT_THROW((void)readVerifyReport(tmp / "nowhere"), core::InputError);
    fs::remove(tmp / "v" / "simulated.stl");
    EXPECT_THROW((void)readVerifyReport(tmp / "v"), core::InputError);
}

} // namespace
} // namespace fresa::cam
