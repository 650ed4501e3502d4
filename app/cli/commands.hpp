// Fresa CLI — the subcommands. Each declares its parameters once (core::ParamTable), and
// its help text and flags come from that declaration.
// SPDX-License-Identifier: GPL-3.0-or-later
#pragma once

#include "cli/cli.hpp"
#include "fresa/core/params.hpp"

#include <string>
#include <vector>

namespace fresa::cli {

struct Command {
    std::string name;
    std::string summary;                    ///< one line for `fresa --help`
    std::string usage;                      ///< "fresa info FILE [options]"
    std::string description;                ///< paragraph for `fresa info --help`
    std::vector<core::ParamInfo> params;    ///< from the command's ParamTable
    int (*run)(const std::vector<std::string>& words, const GuiLauncher& gui);
};

const std::vector<Command>& commands();
std::string commandHelp(const Command& c);

int runInfo(const std::vector<std::string>& words, const GuiLauncher&);
int runConvert(const std::vector<std::string>& words, const GuiLauncher&);
int runGuiCommand(const std::vector<std::string>& words, const GuiLauncher&);
int runBench(const std::vector<std::string>& words, const GuiLauncher&);
int runPlan(const std::vector<std::string>& words, const GuiLauncher&);
int runBenchPlan(const std::string& dataDir);
int runJob(const std::vector<std::string>& words, const GuiLauncher&);
int runBenchJob(const std::string& dataDir);
const std::vector<core::ParamInfo>& jobParams();
const std::vector<core::ParamInfo>& planParams();
int runVerify(const std::vector<std::string>& words, const GuiLauncher&);
int runBenchVerify(const std::string& dataDir, double resolution = 0.05);
const std::vector<core::ParamInfo>& verifyParams();
int runSkeleton(const std::vector<std::string>& words, const GuiLauncher&);
int runCompose(const std::vector<std::string>& words, const GuiLauncher&);
const std::vector<core::ParamInfo>& composeParams();
int runPorts(const std::vector<std::string>& words, const GuiLauncher&);
int runDemoModel(const std::vector<std::string>& words, const GuiLauncher&);

const std::vector<core::ParamInfo>& infoParams();
const std::vector<core::ParamInfo>& convertParams();
const std::vector<core::ParamInfo>& guiParams();
const std::vector<core::ParamInfo>& benchParams();

} // namespace fresa::cli
