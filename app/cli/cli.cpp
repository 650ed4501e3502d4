// SPDX-License-Identifier: GPL-3.0-or-later
#include "cli/cli.hpp"

#include "cli/args.hpp"
#include "cli/cmd_machine.hpp"
#include "cli/commands.hpp"
#include "fresa/core/demo_model.hpp"
#include "fresa/core/error.hpp"

#include <csignal>
#include <cstdio>
#include <new>
#include <sstream>

namespace fresa::cli {

const std::vector<Command>& commands()
{
    static const std::vector<Command> list{
        {"gui", "open the desktop app (the default with no subcommand)", "fresa gui [FILE] [options]",
         "Opens the Fresa window, optionally with a model. With --screenshot it renders the window "
         "to a PNG and exits (works under xvfb-run).",
         guiParams(), &runGuiCommand},
        {"info", "check a mesh and print the report", "fresa info FILE [options]",
         "Reads a mesh (STL, OBJ, PLY, OFF, 3MF) and prints counts, bounding box, components, "
         "boundary and non-manifold edges, orientation, degenerate faces, self-intersections, "
         "genus and a guess of the units. Exit 1 if the file cannot be read.",
         infoParams(), &runInfo},
        {"convert", "convert a mesh between formats", "fresa convert IN OUT [options]",
         "Converts between STL, OBJ, PLY and OFF (and reads 3MF). The output format follows OUT's "
         "extension. The output is written to a temporary file and renamed, so a failure never "
         "leaves a half-written file.",
         convertParams(), &runConvert},
        {"plan", "plan the 4-axis fabrication of a model", "fresa plan MODEL -o DIR [options]",
         "Scales the model to the stock, prefilters it (Taubin), computes its saliency, finds the best "
         "rotation axis, the per-face visibility and the segmentation into charts (seed appendix A). "
         "Writes DIR/plan.json (deterministic), DIR/timings.json and DIR/segmentation.ply.",
         planParams(), &runPlan},
        {"job", "make the G-code job (all setups) of a model or a plan", "fresa job MODEL|PLAN_DIR -o DIR [options]",
         "Plans the model first (with the plan options) or reads a plan folder, then makes every setup's "
         "roughing and finishing toolpaths and writes DIR/NN-<setup>.<ext> (one program per setup, in "
         "order: .tap UCCNC, .nc grblHAL/GRBL, .ngc LinuxCNC), DIR/setup-sheet.html and DIR/job.json.",
         jobParams(), &runJob},
        {"verify", "simulate a job on one stock and compare it with the model", "fresa verify JOB_DIR [options]",
         "Parses the job's programs back, cuts one tri-dexel stock with all of them in order (A axis and end "
         "setups included), checks rapids, shank and holder contact, travel, A limits, spindle and program "
         "errors (each with program and line), and compares the result with the model. Writes REPORT_DIR "
         "(default JOB_DIR/verify)/report.html with pictures, verify.json and simulated.stl. Exit 0 when within "
         "tolerance with no finding, 3 when verification fails, 1 for bad input.",
         verifyParams(), &runVerify},
        {"skeleton", "print the joint tree of a rigged character", "fresa skeleton FILE",
         "Loads a rigged character (glTF/GLB through tinygltf; FBX, X, Collada and others through "
         "assimp) and prints its joints as a tree with the number of vertices each influences.",
         {}, &runSkeleton},
        {"compose", "compose rigged characters: remove, detach, replace on joints (SkinMixer)",
         "fresa compose --in A --in B --op replace:A:JOINT:B:JOINT[:h] --op remove:A:JOINT ... -o OUT.glb "
         "[--fabrication OUT.stl] [options]",
         "Loads the characters (glTF/GLB, FBX, X, Collada), performs the queued operations together (seed 4.2.7: "
         "one field per operation; a replace moves the donor so the two joints' rest poses match) and writes the "
         "composed character as glTF 2.0 (mesh, skeleton, weights, inverse bind matrices). Inputs are named by file "
         "stem or 0-based index, joints as in the files (fresa skeleton FILE); root and leaf joints are refused. "
         "glTF stores triangles: the polygon (quad) layout is written as OUT's stem + .obj beside it (same vertex "
         "order, named in meshes[0].extras.fresaPolygonLayout). The new surface is triangles (the quadrangulation "
         "of seed 4.2.5 is not done yet). --fabrication writes the rest-pose surface re-meshed closed and manifold "
         "(union of the components) for fresa plan. Prints the stage times of seed Table 4.1. Outputs are written "
         "only when everything succeeded, each atomically. Exit 1 for bad input, 2 for usage errors.",
         composeParams(), &runCompose},
        {"demo-model", "write the procedural demo figurine", "fresa demo-model OUT [options]",
         "Writes the demo figurine that ships with Fresa (resources/demo/figurine.stl is this "
         "command's output with the defaults).",
         core::demoFigurineParamTable().infos(), &runDemoModel},
        {"send", "stream G-code files to a GRBL/grblHAL controller",
         "fresa send FILE... (--port SPEC | --tcp HOST:PORT) [options]",
         "Streams the FILEs in order (character counting) to the controller at SPEC: a serial device, a pty "
         "path or tcp:HOST:PORT. Before connecting, every file is checked against --machine (travel, A limits) "
         "and refused when it does not fit; after connecting, against the controller's axes and, with soft "
         "limits on, its travel and work offset. Between files, and at every M0 (a manual tool change), it "
         "shows the instructions and waits for Enter on stdin ('stop' or a closed stdin stops). --check runs "
         "the files through $C and reports every error line without cutting; --check-first cuts only after a "
         "clean check. --from-line N resumes the first file at line N with the units, modes, feed, spindle and "
         "position rebuilt. Writes a job log (JSON Lines) as it goes; Ctrl-C holds and stops cleanly. UCCNC "
         "machines (the Stepcraft profile) are refused: load the job folder in UCCNC instead.",
         sendParams(), &runSend},
        {"controller-sim", "run the simulated GRBL/grblHAL controller", "fresa controller-sim [--pty | --tcp PORT] [options]",
         "Serves a simulated controller on a pseudo-terminal or 127.0.0.1:PORT and prints where; stops on "
         "Ctrl-C or when stdin closes.",
         controllerSimParams(), &runControllerSim},
        {"ports", "list the serial ports (for connecting a machine)", "fresa ports",
         "Lists the serial ports with their transport, USB VID:PID, serial number and description.",
         {}, &runPorts},
        {"bench", "run a benchmark and print its figures", "fresa bench io|plan|job|verify|send|ui|compose [options]",
         "io: reading speed (MB/s) of kitten.obj from the shared data and of a generated "
         "1M-triangle binary STL. plan: the planning phases on every shared model beside the "
         "paper's Table A.1 timings. job: drop-cutter points/s on a 148 K-triangle kitten and the whole "
         "kitten job. verify: the kitten job simulated and compared at 0.05 mm. send: streaming over a simulated 115,200-baud pty to the simulated "
         "controller: lines/s against the link's capacity, buffer fill, sender CPU. ui: the window's event-loop "
         "lateness while it plans the kitten in the background (needs a display: xvfb-run -a). compose: the "
         "SkinMixer operations on the assimp test characters with the stage times of seed Table 4.1.",
         benchParams(), &runBench},
    };
    return list;
}

std::string commandHelp(const Command& c)
{
    std::ostringstream out;
    out << "Usage: " << c.usage << "\n\n" << c.description << "\n";
    if (!c.params.empty()) out << "\nOptions:\n" << core::formatParamHelp(c.params);
    out << "  -h, --help                  show this help\n";
    return out.str();
}

namespace {

std::string mainHelp()
{
    std::ostringstream out;
    out << "Fresa " FRESA_VERSION " — 4-axis CAM workstation\n\n"
        << "Usage: fresa [SUBCOMMAND] [ARGS...]\n"
        << "       fresa               open the desktop app\n\n"
        << "Subcommands:\n";
    for (const auto& c : commands()) {
        std::string name = "  " + c.name;
        name.resize(16, ' ');
        out << name << c.summary << "\n";
    }
    out << "\n  fresa SUBCOMMAND --help   shows the options of a subcommand.\n"
        << "  fresa --version           prints the version.\n\n"
        << "Exit codes: 0 success, 1 bad input or failed operation, 2 usage error.\n";
    return out.str();
}

int dispatch(int argc, char** argv, const GuiLauncher& gui)
{
    std::vector<std::string> words(argv + 1, argv + argc);
    if (words.empty()) return runGuiCommand({}, gui);
    const std::string sub = words.front();
    if (sub == "-h" || sub == "--help" || sub == "help") {
        if (sub == "help" && words.size() > 1) {
            for (const auto& c : commands())
                if (c.name == words[1]) {
                    std::fputs(commandHelp(c).c_str(), stdout);
                    return Success;
                }
        }
        std::fputs(mainHelp().c_str(), stdout);
        return Success;
    }
    if (sub == "--version" || sub == "version") {
        std::puts("fresa " FRESA_VERSION);
        return Success;
    }
    for (const auto& c : commands()) {
        if (c.name != sub) continue;
        std::vector<std::string> rest(words.begin() + 1, words.end());
        for (const auto& w : rest) {
            if (w == "-h" || w == "--help") {
                std::fputs(commandHelp(c).c_str(), stdout);
                return Success;
            }
        }
        return c.run(rest, gui);
    }
    // `fresa model.stl` opens the model in the window, like most desktop apps.
    if (sub.rfind("-", 0) != 0 && words.size() == 1 && sub.find('.') != std::string::npos) {
        return runGuiCommand(words, gui);
    }
    std::vector<std::string> names;
    for (const auto& c : commands()) names.push_back(c.name);
    const std::string near = closestName(sub, names);
    throw core::UsageError("unknown subcommand '" + sub + "'" + (near.empty() ? "" : " (did you mean '" + near + "'?)") +
                           "; see fresa --help");
}

} // namespace

const char* version() { return FRESA_VERSION; }

int main(int argc, char** argv, const GuiLauncher& gui)
{
    // A closed pipe (fresa info x | head) must give an error return, not death by SIGPIPE.
    std::signal(SIGPIPE, SIG_IGN);
    try {
        return dispatch(argc, argv, gui);
    } catch (const core::UsageError& e) {
        std::fprintf(stderr, "fresa: %s\n", e.what());
        return Usage;
    } catch (const core::Cancelled& e) {
        std::fprintf(stderr, "fresa: %s\n", e.what());
        return BadInput;
    } catch (const core::Error& e) {
        std::fprintf(stderr, "fresa: error: %s\n", e.what());
        return BadInput;
    } catch (const std::bad_alloc&) {
        std::fprintf(stderr, "fresa: error: out of memory\n");
        return BadInput;
    } catch (const std::exception& e) {
        std::fprintf(stderr, "fresa: internal error: %s\n", e.what());
        return BadInput;
    }
}

} // namespace fresa::cli
