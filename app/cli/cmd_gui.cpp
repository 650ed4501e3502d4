// SPDX-License-Identifier: GPL-3.0-or-later
// `fresa gui`: parses the window options and hands over to the Qt app.
#include "cli/args.hpp"
#include "cli/commands.hpp"

#include <cstdio>

namespace fresa::cli {

namespace {
struct GuiParams {
    std::string open;
    std::string screenshot;
    std::string size = "1400x900";
    std::string workspace;
    bool run = false;
    std::string planSet;  ///< repeatable; read from the parsed flags in order
    std::string jobSet;   ///< repeatable, like planSet
    int setup = 0;
    bool machineSim = false;
    bool latencyReport = false;
};

const core::ParamTable<GuiParams>& guiTable()
{
    static const core::ParamTable<GuiParams> t{
        {"open", &GuiParams::open, "model file (STL, OBJ, PLY, OFF, 3MF) or project (.fresa) to open"},
        {"screenshot", &GuiParams::screenshot, "render the window to this PNG file and exit"},
        {"size", &GuiParams::size, "window size in pixels, WIDTHxHEIGHT"},
        {"workspace", &GuiParams::workspace, "workspace to show", {"", "compose", "model", "plan", "toolpaths", "simulate", "machine"}},
        {"run", &GuiParams::run,
         "run the workspace's main action and wait for it (plan; toolpaths: the plan, then the toolpaths; "
         "simulate: those, then the verification)"},
        {"plan-set", &GuiParams::planSet, "NAME=VALUE: a plan parameter for --run (repeatable)"},
        {"job-set", &GuiParams::jobSet, "NAME=VALUE: a job parameter for --run in the toolpaths workspace (repeatable)"},
        {"setup", &GuiParams::setup, "", 0, 999,
         "with --workspace toolpaths --run: the setup (1-based) shown for the screenshot; 0 the first"},
        {"machine-sim", &GuiParams::machineSim,
         "connect the Machine workspace to the built-in simulated controller at start"},
        {"latency-report", &GuiParams::latencyReport,
         "with --run --screenshot: print the UI event loop's worst lateness while the work runs"},
    };
    return t;
}
} // namespace

const std::vector<core::ParamInfo>& guiParams()
{
    static const auto p = guiTable().infos();
    return p;
}

int runGuiCommand(const std::vector<std::string>& words, const GuiLauncher& gui)
{
    const ParsedArgs args = parseArgs(words, guiParams());
    GuiParams p;
    applyFlags(guiTable(), p, args);
    if (args.positional.size() > 1) throw core::UsageError("fresa gui takes at most one FILE");
    if (!args.positional.empty()) {
        if (!p.open.empty()) throw core::UsageError("give the model either as FILE or with --open, not both");
        p.open = args.positional.front();
    }
    app::GuiOptions options;
    options.openFile = p.open;
    options.screenshot = p.screenshot;
    options.workspace = p.workspace;
    options.runPlan = p.run;
    options.setup = p.setup;
    options.machineSim = p.machineSim;
    options.latencyReport = p.latencyReport;
    for (const auto& [name, value] : args.flags) {
        if (name != "plan-set" && name != "job-set") continue;
        const auto eq = value.find('=');
        if (eq == std::string::npos || eq == 0)
            throw core::UsageError("--" + name + ": expected NAME=VALUE, got '" + value + "'");
        (name == "plan-set" ? options.planOverrides : options.jobOverrides)
            .emplace_back(value.substr(0, eq), value.substr(eq + 1));
    }
    int w = 0, h = 0;
    char x = 0;
    if (std::sscanf(p.size.c_str(), "%d%c%d", &w, &x, &h) != 3 || (x != 'x' && x != 'X') || w < 200 || h < 150 ||
        w > 8192 || h > 8192) {
        throw core::UsageError("--size: expected WIDTHxHEIGHT between 200x150 and 8192x8192, got '" + p.size + "'");
    }
    options.width = w;
    options.height = h;
    if (!gui) throw core::UsageError("this fresa was built without the GUI (FRESA_BUILD_GUI=OFF)");
    // Qt wants argv for its own options (-platform ...); give it just the program name.
    static char program[] = "fresa";
    char* argv[] = {program, nullptr};
    return gui(1, argv, options);
}

} // namespace fresa::cli
