// SPDX-License-Identifier: GPL-3.0-or-later
// The .fresa project file: round trip, stable bytes, relative paths, and the clear errors for
// broken, foreign, newer and mistyped files.
#include "cli/project.hpp"

#include "fresa/core/error.hpp"

#include "test_support.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <fstream>

namespace fresa::app {
namespace {

namespace fs = std::filesystem;

Project sample(const fs::path& dir)
{
    Project p;
    p.model = dir / "models" / "kitten.obj";
    p.modelSha256 = std::string(64, 'a');
    p.planParameters = {{"stock-diameter", "72"}, {"axis-candidates", "200"}};
    p.machine = "stepcraft-2840-4th-axis";
    p.post = "grblhal";
    p.jobParameters = {{"grid-cell", "0.75"}, {"material", "pvc"}};
    p.workspace = "toolpaths";
    p.hasPlan = true;
    p.hasJob = true;
    p.resultPlanParameters = {{"stock-diameter", "72"}, {"axis-candidates", "100"}};
    p.resultMachine = "stepcraft-2840-4th-axis";
    p.resultPost = "uccnc";
    p.resultJobParameters = {{"grid-cell", "0.5"}};
    p.planFingerprint = std::string(64, 'b');
    p.jobFingerprint = std::string(64, 'c');
    p.units = "cm";
    p.hasVerify = true;
    p.verifyFingerprint = std::string(64, 'd');
    return p;
}

std::string errorOf(const std::string& text, const fs::path& file = "/work/p/a.fresa")
{
    try {
        parseProject(text, file);
    } catch (const core::InputError& e) {
        return e.what();
    }
    return "(no error)";
}

TEST(Project, RoundTripKeepsEveryFieldAndTheBytesAreStable)
{
    const fs::path dir = "/work/projects";
    const fs::path file = dir / "cat.fresa";
    const Project p = sample(dir);
    const std::string text = projectJson(p, file);
    const Project back = parseProject(text, file);
    EXPECT_EQ(back.model, p.model);
    EXPECT_EQ(back.modelSha256, p.modelSha256);
    EXPECT_EQ(back.planParameters, p.planParameters);
    EXPECT_EQ(back.machine, p.machine);
    EXPECT_EQ(back.post, p.post);
    EXPECT_EQ(back.jobParameters, p.jobParameters);
    EXPECT_EQ(back.workspace, p.workspace);
    EXPECT_TRUE(back.hasPlan);
    EXPECT_TRUE(back.hasJob);
    EXPECT_EQ(back.resultPlanParameters, p.resultPlanParameters);
    EXPECT_EQ(back.resultMachine, p.resultMachine);
    EXPECT_EQ(back.resultPost, p.resultPost);
    EXPECT_EQ(back.resultJobParameters, p.resultJobParameters);
    EXPECT_EQ(back.planFingerprint, p.planFingerprint);
    EXPECT_EQ(back.jobFingerprint, p.jobFingerprint);
    EXPECT_EQ(back.units, "cm");
    EXPECT_TRUE(back.hasVerify);
    EXPECT_EQ(back.verifyFingerprint, p.verifyFingerprint);
    // Saving what was read gives the same bytes (golden-friendly, diff-friendly).
    EXPECT_EQ(projectJson(back, file), text);
    // The model below the project's folder is stored relative, with '/'.
    EXPECT_NE(text.find("\"path\": \"models/kitten.obj\""), std::string::npos) << text;
    EXPECT_NE(text.find("\"folder\": \"cat.fresa.d\""), std::string::npos) << text;
    EXPECT_EQ(projectResultsDir(file), fs::path("/work/projects/cat.fresa.d"));
}

TEST(Project, ModelPathsAreRelativeBesideTheProjectAndAbsoluteFarAway)
{
    const fs::path file = "/work/projects/a/cat.fresa";
    Project p = sample("/work/projects/a");
    p.model = "/work/projects/models/kitten.obj";  // one folder up: still relative
    std::string text = projectJson(p, file);
    EXPECT_NE(text.find("\"path\": \"../models/kitten.obj\""), std::string::npos) << text;
    EXPECT_EQ(parseProject(text, file).model, p.model);
    p.model = "/data/meshes/kitten.obj";  // elsewhere: absolute
    text = projectJson(p, file);
    EXPECT_NE(text.find("\"path\": \"/data/meshes/kitten.obj\""), std::string::npos) << text;
    EXPECT_EQ(parseProject(text, file).model, p.model);
    // A project moved together with its model finds the model at its new place.
    p.model = "/work/projects/a/kitten.obj";
    text = projectJson(p, file);
    EXPECT_EQ(parseProject(text, "/elsewhere/cat.fresa").model, fs::path("/elsewhere/kitten.obj"));
}

TEST(Project, BrokenForeignNewerAndMistypedFilesGetClearErrors)
{
    const std::string good = projectJson(sample("/work/p"), "/work/p/a.fresa");
    // Broken JSON names the file and the line.
    std::string broken = good.substr(0, good.size() / 2);
    std::string e = errorOf(broken);
    EXPECT_NE(e.find("a.fresa"), std::string::npos) << e;
    EXPECT_NE(e.find("broken JSON"), std::string::npos) << e;
    EXPECT_NE(e.find("line " + std::to_string(1 + std::count(broken.begin(), broken.end(), '\n'))), std::string::npos) << e;
    // Another kind of JSON file.
    e = errorOf(R"({"format": "fresa-plan", "version": 1})");
    EXPECT_NE(e.find("not a Fresa project"), std::string::npos) << e;
    e = errorOf("[1, 2]");
    EXPECT_NE(e.find("not a Fresa project"), std::string::npos) << e;
    // Newer version.
    std::string newer = good;
    newer.replace(newer.find("\"version\": 1"), 12, "\"version\": 7");
    e = errorOf(newer);
    EXPECT_NE(e.find("newer Fresa"), std::string::npos) << e;
    EXPECT_NE(e.find("version 7"), std::string::npos) << e;
    // Missing model, a number where text is expected, a job without its plan.
    e = errorOf(R"({"format": "fresa-project", "version": 1})");
    EXPECT_NE(e.find("\"model\""), std::string::npos) << e;
    e = errorOf(R"({"format": "fresa-project", "version": 1, "model": {"path": "k.obj"},
                    "plan": {"parameters": {"stock-diameter": 72}}})");
    EXPECT_NE(e.find("plan.parameters.stock-diameter"), std::string::npos) << e;
    EXPECT_NE(e.find("must be text"), std::string::npos) << e;
    e = errorOf(R"({"format": "fresa-project", "version": 1, "model": {"path": "k.obj"},
                    "results": {"plan": false, "job": true}})");
    EXPECT_NE(e.find("a job needs its plan"), std::string::npos) << e;
    e = errorOf(R"({"format": "fresa-project", "version": 1, "model": {"path": "k.obj"},
                    "results": {"plan": true, "job": false, "verify": true}})");
    EXPECT_NE(e.find("a verification needs its job"), std::string::npos) << e;
    e = errorOf(R"({"format": "fresa-project", "version": 1, "model": {"path": "k.obj", "units": "furlong"}})");
    EXPECT_NE(e.find("model.units"), std::string::npos) << e;
    EXPECT_NE(e.find("furlong"), std::string::npos) << e;
    e = errorOf(R"({"format": "fresa-project", "version": "1", "model": {"path": "k.obj"}})");
    EXPECT_NE(e.find("whole number"), std::string::npos) << e;
    // A minimal file is enough: defaults for the rest.
    const Project minimal = parseProject(R"({"format": "fresa-project", "version": 1, "model": {"path": "k.obj"}})",
                                         "/work/p/a.fresa");
    EXPECT_EQ(minimal.model, fs::path("/work/p/k.obj"));
    EXPECT_TRUE(minimal.planParameters.empty());
    EXPECT_FALSE(minimal.hasPlan);
    EXPECT_FALSE(minimal.hasVerify);
    EXPECT_TRUE(minimal.units.empty());
}

TEST(Project, WriteIsAtomicAndReadNamesAMissingFile)
{
    const test::TempDir temp;
    const fs::path dir = temp.path();
    const fs::path file = dir / "cat.fresa";
    const Project p = sample(dir);
    writeProject(p, file);
    EXPECT_EQ(readProject(file).planParameters, p.planParameters);
    for (const auto& entry : fs::directory_iterator(dir))  // no temporary left behind
        EXPECT_EQ(entry.path().filename(), "cat.fresa") << entry.path();
    try {
        readProject(dir / "missing.fresa");
        ADD_FAILURE() << "no error";
    } catch (const core::InputError& e) {
        EXPECT_NE(std::string(e.what()).find("missing.fresa"), std::string::npos) << e.what();
    }
    // A folder that does not exist: an OutputError, nothing written.
    EXPECT_THROW(writeProject(p, dir / "no" / "such" / "cat.fresa"), core::OutputError);
}

} // namespace
} // namespace fresa::app
