// SPDX-License-Identifier: GPL-3.0-or-later
#include "gui/simulate_worker.hpp"

#include "gui/job_worker.hpp"

#include "fresa/core/error.hpp"
#include "fresa/core/io.hpp"

#include <algorithm>
#include <array>
#include <atomic>
#include <chrono>
#include <cmath>
#include <fstream>
#include <limits>
#include <numbers>
#include <optional>
#include <sstream>
#include <unistd.h>

namespace fresa::app {

namespace fs = std::filesystem;

SimulationPose SimulationInput::poseAt(std::size_t position) const
{
    SimulationPose pose;
    if (steps.empty()) return pose;
    if (position == 0) {
        const gcode::Move& first = moves[steps.front().firstMove];
        pose.setup = steps.front().setup;
        pose.position = first.start;
        pose.tool = first.tool;
        return pose;
    }
    const SimulationStep& s = steps[std::min(position, steps.size()) - 1];
    const gcode::Move& last = moves[s.endMove - 1];
    pose.setup = s.setup;
    pose.line = s.line;
    pose.position = last.end;
    pose.tool = last.tool;
    return pose;
}

int SimulationInput::setupAt(std::size_t position) const
{
    if (setupFirstStep.size() < 2) return 0;
    const auto n = static_cast<int>(setupFirstStep.size()) - 1;
    // The last setup whose first step is at or before `position`.
    const auto it = std::upper_bound(setupFirstStep.begin(), setupFirstStep.end() - 1, position);
    return std::clamp(static_cast<int>(it - setupFirstStep.begin()) - 1, 0, n - 1);
}

std::size_t SimulationInput::positionOfLine(int setup, int line) const
{
    const auto s = static_cast<std::size_t>(setup);
    for (std::size_t k = setupFirstStep[s]; k < setupFirstStep[s + 1]; ++k)
        if (steps[k].line >= line) return k + 1;
    return setupFirstStep[s];
}

const cam::VerifyTool* SimulationInput::tool(int id) const
{
    for (const auto& t : input.tools)
        if (t.id == id) return &t;
    return nullptr;
}

Eigen::Isometry3d stockToWork(const cam::VerifySetup& setup, double aDeg)
{
    Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
    if (setup.kind == cam::VerifySetup::Kind::Side) {
        t.linear() = Eigen::AngleAxisd(aDeg * std::numbers::pi / 180.0, Eigen::Vector3d::UnitX()).toRotationMatrix();
    } else {
        t.linear() = setup.rotation;
        t.translation() = setup.offset;
    }
    return t;
}

double cutSimulationMove(cam::DexelStock& stock, const SimulationInput& in, const cam::VerifySetup& setup,
                         const gcode::Move& m)
{
    if (m.start == m.end) return 0.0;
    const cam::VerifyTool* tool = in.tool(m.tool);
    if (!tool) return 0.0;  // runVerify reports it as a program error and cuts nothing either
    if (setup.kind == cam::VerifySetup::Kind::Side) return stock.cut(tool->cutter, m.start, m.end, in.chordTolerance);
    return stock.cut(tool->cutter, core::Vec3(m.start.x, m.start.y, m.start.z), core::Vec3(m.end.x, m.end.y, m.end.z),
                     setup.rotation, setup.offset, in.chordTolerance);
}

namespace {

std::string readText(const fs::path& file)
{
    std::ifstream in(file, std::ios::binary);
    if (!in) throw core::InputError(file, "cannot read the program");
    std::ostringstream s;
    s << in.rdbuf();
    return s.str();
}

/// The canonical moves of every setup, chained as runVerify chains them (cam/src/verify.cpp:
/// the same interpreter settings and park position; keep the two in step).
void interpretSetups(SimulationInput& sim, double parkHeight)
{
    const cam::VerifyInput& input = sim.input;
    const double r = input.stockDiameter / 2;
    std::optional<gcode::MachineState> state;
    sim.setupFirstStep.clear();
    for (std::size_t k = 0; k < input.setups.size(); ++k) {
        const cam::VerifySetup& setup = input.setups[k];
        sim.setupFirstStep.push_back(sim.steps.size());
        double top = r;
        if (setup.kind != cam::VerifySetup::Kind::Side) {
            top = -std::numeric_limits<double>::infinity();
            for (int c = 0; c < 8; ++c) {
                const core::Vec3 p((c & 1) ? input.stockLength : 0.0, (c & 2) ? r : -r, (c & 4) ? r : -r);
                top = std::max(top, (setup.rotation * p + setup.offset).z());
            }
        }
        gcode::InterpretParams ip;
        ip.arcTolerance = sim.chordTolerance;
        ip.manualToolChangeAtPause = true;
        const gcode::Vec4 park{0.0, 0.0, top + parkHeight, state ? state->position.a : 0.0};
        if (state) {
            ip.initialState = *state;
            ip.initialState->position = park;
        } else {
            ip.startPosition = park;
        }
        gcode::InterpretResult run = gcode::interpret(setup.program, ip, nullptr);
        state = run.finalState;
        for (const gcode::Move& m : run.moves) {
            const bool motion = m.kind == gcode::Move::Rapid || m.kind == gcode::Move::Home ||
                                m.kind == gcode::Move::Feed || m.kind == gcode::Move::ArcFeed;
            if (!motion) continue;
            const bool sameBlock = !sim.steps.empty() && sim.steps.size() > sim.setupFirstStep.back() &&
                                   sim.steps.back().line == m.line;
            if (!sameBlock) sim.steps.push_back({static_cast<int>(k), m.line, sim.moves.size(), sim.moves.size()});
            sim.moves.push_back(m);
            sim.steps.back().endMove = sim.moves.size();
        }
    }
    sim.setupFirstStep.push_back(sim.steps.size());
}

} // namespace

std::shared_ptr<SimulationInput> prepareSimulation(const JobOutcome& outcome, const fs::path& stageRoot,
                                                   double chordTolerance, double parkHeight, core::Progress& progress)
{
    if (!(chordTolerance > 0) || !(parkHeight >= 0)) throw core::UsageError("simulation: chord tolerance must be > 0 mm");
    const auto start = std::chrono::steady_clock::now();
    auto sim = std::make_shared<SimulationInput>();
    sim->chordTolerance = chordTolerance;
    progress.report(0.0, "staging the job");
    // A folder of its own per run: an earlier, cancelled run may still be writing its own.
    static std::atomic<unsigned> counter{0};
    const fs::path dir = stageRoot / ("job-" + std::to_string(::getpid()) + "-" + std::to_string(++counter));
    struct Cleanup {
        fs::path path;
        ~Cleanup()
        {
            std::error_code ignored;
            fs::remove_all(path, ignored);
        }
    } cleanup{dir};
    exportJobFolder(outcome, dir);
    progress.report(0.5, "reading the programs");
    fs::path model;
    if (!outcome.planOutcome) {
        // No plan folder beside the job: the job's own model is in the plan's frame.
        model = dir / "model.ply";
        core::writeMesh(outcome.plan.model, model);
    }
    sim->input = cam::readVerifyInput(dir, model);
    sim->input.machine = outcome.request.machine;
    for (const cam::VerifySetup& s : sim->input.setups) sim->programText.push_back(readText(dir / s.file));
    progress.report(0.8, "reading the programs");
    interpretSetups(*sim, parkHeight);
    sim->seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    progress.report(1.0, "reading the programs");
    return sim;
}

std::vector<double> transferDeviation(const core::Mesh& model, const std::vector<double>& deviation,
                                      const core::Mesh& part)
{
    std::vector<double> out(part.vertexCount(), 0.0);
    const std::size_t n = std::min(model.vertexCount(), deviation.size());
    if (n == 0) return out;
    core::BoundingBox box;
    for (std::size_t v = 0; v < n; ++v) box.extend(model.vertices[v]);
    // About 2 model vertices per occupied cell on a surface: cell ~ sqrt(area / n).
    const core::Vec3 size = box.size();
    const double extent = std::max({size.x(), size.y(), size.z(), 1e-9});
    const double area = 2 * (size.x() * size.y() + size.y() * size.z() + size.z() * size.x());
    const double cell = std::max(extent / 512, std::sqrt(std::max(area, 1e-12) / static_cast<double>(n)) * 1.5);
    std::array<int, 3> dims;
    for (int a = 0; a < 3; ++a) dims[a] = std::max(1, static_cast<int>(std::ceil(size[a] / cell)) + 1);
    const auto cellOf = [&](const core::Vec3& p, int a) {
        return std::clamp(static_cast<int>(std::floor((p[a] - box.min[a]) / cell)), 0, dims[a] - 1);
    };
    const auto key = [&](int x, int y, int z) {
        return (static_cast<std::size_t>(z) * static_cast<std::size_t>(dims[1]) + static_cast<std::size_t>(y)) *
                   static_cast<std::size_t>(dims[0]) + static_cast<std::size_t>(x);
    };
    const std::size_t cells = static_cast<std::size_t>(dims[0]) * dims[1] * dims[2];
    std::vector<std::uint32_t> first(cells + 1, 0), order(n);
    for (std::size_t v = 0; v < n; ++v) {
        const auto& p = model.vertices[v];
        ++first[key(cellOf(p, 0), cellOf(p, 1), cellOf(p, 2)) + 1];
    }
    for (std::size_t c = 0; c < cells; ++c) first[c + 1] += first[c];
    {
        std::vector<std::uint32_t> fill(first.begin(), first.end() - 1);
        for (std::size_t v = 0; v < n; ++v) {
            const auto& p = model.vertices[v];
            order[fill[key(cellOf(p, 0), cellOf(p, 1), cellOf(p, 2))]++] = static_cast<std::uint32_t>(v);
        }
    }
    for (std::size_t i = 0; i < part.vertexCount(); ++i) {
        const core::Vec3& p = part.vertices[i];
        const int cx = cellOf(p, 0), cy = cellOf(p, 1), cz = cellOf(p, 2);
        // Distance from p to the outside of the searched block of cells: rings grow until the
        // best candidate is nearer than anything outside them.
        double best = std::numeric_limits<double>::infinity();
        std::uint32_t bestVertex = 0;
        for (int ring = 0;; ++ring) {
            for (int z = cz - ring; z <= cz + ring; ++z)
                for (int y = cy - ring; y <= cy + ring; ++y)
                    for (int x = cx - ring; x <= cx + ring; ++x) {
                        if (std::max({std::abs(x - cx), std::abs(y - cy), std::abs(z - cz)}) != ring) continue;
                        if (x < 0 || y < 0 || z < 0 || x >= dims[0] || y >= dims[1] || z >= dims[2]) continue;
                        const std::size_t c = key(x, y, z);
                        for (std::uint32_t k = first[c]; k < first[c + 1]; ++k) {
                            const std::uint32_t v = order[k];
                            const double d = (model.vertices[v] - p).squaredNorm();
                            if (d < best || (d == best && v < bestVertex)) {
                                best = d;
                                bestVertex = v;
                            }
                        }
                    }
            // Everything beyond this ring is at least (ring + distance to the cell wall) away;
            // the cell wall distance is >= 0, so `ring * cell` is a safe bound.
            const bool covered = cx - ring <= 0 && cy - ring <= 0 && cz - ring <= 0 && cx + ring >= dims[0] - 1 &&
                                 cy + ring >= dims[1] - 1 && cz + ring >= dims[2] - 1;
            if (covered || (std::isfinite(best) && std::sqrt(best) <= ring * cell)) break;
        }
        out[i] = deviation[bestVertex];
    }
    return out;
}

PrepareWorker::PrepareWorker(QObject* parent) : QObject(parent) {}
PrepareWorker::~PrepareWorker() = default;
void PrepareWorker::invalidate() { jobs_.invalidate(); }

std::shared_ptr<QtProgress> PrepareWorker::run(std::shared_ptr<const JobOutcome> outcome, const fs::path& stageRoot,
                                               std::uint64_t jobId, double chordTolerance, double parkHeight)
{
    return jobs_.start([this, outcome = std::move(outcome), stageRoot, jobId, chordTolerance,
                        parkHeight](QtProgress& progress, std::uint64_t generation) {
        std::shared_ptr<SimulationInput> sim;
        const JobEnd end = runGuarded(
            [&] {
                sim = prepareSimulation(*outcome, stageRoot, chordTolerance, parkHeight, progress);
                sim->jobId = jobId;
            },
            QStringLiteral("not enough memory to read the job's programs"),
            QStringLiteral("preparing the simulation failed: "));
        postJobEnd(this, jobs_, generation, sim, end);
    });
}

VerifyWorker::VerifyWorker(QObject* parent) : QObject(parent) {}
VerifyWorker::~VerifyWorker() = default;
void VerifyWorker::invalidate() { jobs_.invalidate(); }

std::shared_ptr<QtProgress> VerifyWorker::run(std::shared_ptr<const SimulationInput> input,
                                              const cam::VerifyParams& params)
{
    return jobs_.start([this, input = std::move(input), params](QtProgress& progress, std::uint64_t generation) {
        auto outcome = std::make_shared<VerifyOutcome>();
        outcome->input = input;
        outcome->params = params;
        const JobEnd end = runGuarded(
            [&] {
                const auto start = std::chrono::steady_clock::now();
                outcome->result = cam::runVerify(input->input, params, progress);
                outcome->seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
                outcome->partDeviation =
                    transferDeviation(input->input.model, outcome->result.deviation, outcome->result.simulated);
            },
            QStringLiteral("not enough memory to verify at this resolution; try a coarser one"),
            QStringLiteral("verification failed: "));
        postJobEnd(this, jobs_, generation, outcome, end);
    });
}

} // namespace fresa::app
