// SPDX-License-Identifier: GPL-3.0-or-later
// End-to-end tests of `fresa job`: a plan folder of the demo model -> programs, setup sheet,
// job.json; determinism; LinuxCNC's rs274 accepts the .ngc programs; bad inputs.
#include "test_support.hpp"

#include <gtest/gtest.h>

#include <fstream>
#include <regex>
#include <unistd.h>

namespace {

namespace fs = std::filesystem;
using fresa::test::RunResult;
using fresa::test::TempDir;

std::string q(const fs::path& p) { return "'" + p.string() + "'"; }
RunResult run(const std::string& args) { return fresa::test::runFresa(args, 300); }

std::string slurp(const fs::path& p)
{
    std::ifstream in(p, std::ios::binary);
    return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

const fs::path& demo()
{
    static const fs::path p = fresa::test::sourceDir() / "resources" / "demo" / "figurine.stl";
    return p;
}

const std::string kFastPlan = " --axis-candidates 300 --side-directions 36 --taubin-iterations 50";
const std::string kFastJob = " --grid-cell 0.5 --rest-resolution 0.5 --scallop 0.05 --finish-sample-step 0.2";

/// One plan folder of the demo model for the whole file (its own folder: a TempDir is
/// named after the running test and would be wiped by that test's own TempDir).
struct SharedDir {
    fs::path path = fs::temp_directory_path() / ("fresa-test-job-plan-" + std::to_string(::getpid()));
    SharedDir() { fs::remove_all(path); fs::create_directories(path); }
    ~SharedDir() { std::error_code ec; fs::remove_all(path, ec); }
};

const fs::path& planDir()
{
    static SharedDir shared;
    static const fs::path dir = [] {
        const fs::path d = shared.path / "plan";
        const RunResult r = run("plan " + q(demo()) + " -o " + q(d) + kFastPlan);
        EXPECT_EQ(r.exitCode, 0) << r.output;
        return d;
    }();
    return dir;
}

std::vector<fs::path> programs(const fs::path& dir, const std::string& ext)
{
    std::vector<fs::path> out;
    for (const auto& e : fs::directory_iterator(dir))
        if (std::regex_match(e.path().filename().string(), std::regex(R"(\d\d-.+\.)" + ext))) out.push_back(e.path());
    std::sort(out.begin(), out.end());
    return out;
}

TEST(CliJob, FromAPlanFolderDeterministic)
{
    TempDir tmp;
    RunResult r = run("job " + q(planDir()) + " --model " + q(demo()) + " -o " + q(tmp / "a") + kFastJob);
    ASSERT_EQ(r.exitCode, 0) << r.output;
    EXPECT_NE(r.output.find("total estimated machining time"), std::string::npos) << r.output;
    r = run("job " + q(planDir()) + " -o " + q(tmp / "b") + kFastJob);
    ASSERT_EQ(r.exitCode, 0) << r.output;
    const auto a = programs(tmp / "a", "tap"), b = programs(tmp / "b", "tap");
    ASSERT_GE(a.size(), 3u) << "expected side setups and two ends";
    ASSERT_EQ(a.size(), b.size());
    for (std::size_t i = 0; i < a.size(); ++i) {
        EXPECT_EQ(a[i].filename(), b[i].filename());
        EXPECT_EQ(slurp(a[i]), slurp(b[i])) << a[i] << " differs between two identical runs";
        EXPECT_NE(slurp(a[i]).find("M30"), std::string::npos) << a[i];
    }
    EXPECT_EQ(slurp(tmp / "a" / "job.json"), slurp(tmp / "b" / "job.json"));
    const std::string sheet = slurp(tmp / "a" / "setup-sheet.html");
    EXPECT_NE(sheet.find("<svg"), std::string::npos);
    EXPECT_NE(sheet.find("Total estimated time"), std::string::npos);
    EXPECT_EQ(programs(tmp / "a", "tap").front().filename().string().substr(0, 3), "01-");
}

TEST(CliJob, LinuxCncProgramsAcceptedByRs274)
{
    const fs::path rs274 = "/usr/bin/rs274";
    if (!fs::exists(rs274)) GTEST_SKIP() << "rs274 not found: install Debian's linuxcnc-uspace";
    TempDir tmp;
    const RunResult r = run("job " + q(planDir()) + " --post linuxcnc -o " + q(tmp / "j") + kFastJob);
    ASSERT_EQ(r.exitCode, 0) << r.output;
    const auto files = programs(tmp / "j", "ngc");
    ASSERT_FALSE(files.empty());
    for (const auto& f : files) {
        const fs::path log = tmp / (f.filename().string() + ".log");
        const std::string cmd = rs274.string() + " -g " + q(f) + " < /dev/null > " + q(log) + " 2>&1";
        EXPECT_EQ(std::system(cmd.c_str()), 0) << f << " refused by rs274:\n" << slurp(log).substr(0, 4000);
        EXPECT_NE(slurp(log).find("PROGRAM_END()"), std::string::npos) << f;
    }
}

TEST(CliJob, BadInputs)
{
    TempDir tmp;
    // A plan folder checked against another model.
    const fs::path other = tmp / "other.stl";
    std::ofstream(other, std::ios::binary) << slurp(demo()) << " ";
    RunResult r = run("job " + q(planDir()) + " --model " + q(other) + " -o " + q(tmp / "x"));
    EXPECT_EQ(r.exitCode, 1) << r.output;
    EXPECT_NE(r.output.find("another model"), std::string::npos) << r.output;
    EXPECT_FALSE(fs::exists(tmp / "x" / "job.json"));
    // GRBL 1.1 cannot run the side setups (no A axis).
    r = run("job " + q(planDir()) + " --post grbl -o " + q(tmp / "g") + kFastJob);
    EXPECT_EQ(r.exitCode, 1) << r.output;
    EXPECT_NE(r.output.find("GRBL"), std::string::npos) << r.output;
    EXPECT_FALSE(fs::exists(tmp / "g" / "job.json"));
    // Not a plan folder.
    fs::create_directories(tmp / "empty");
    r = run("job " + q(tmp / "empty") + " -o " + q(tmp / "e"));
    EXPECT_EQ(r.exitCode, 1) << r.output;
    EXPECT_NE(r.output.find("plan.json"), std::string::npos) << r.output;
    // Unknown material and machine.
    r = run("job " + q(planDir()) + " --material steel -o " + q(tmp / "m"));
    EXPECT_EQ(r.exitCode, 2) << r.output;
    r = run("job " + q(planDir()) + " --machine nope -o " + q(tmp / "m"));
    EXPECT_EQ(r.exitCode, 1) << r.output;
    EXPECT_NE(r.output.find("stepcraft-2840-4th-axis"), std::string::npos) << "the message lists the profiles: " << r.output;
}

} // namespace
