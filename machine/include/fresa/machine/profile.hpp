// Fresa — machine profiles: what a 4-axis router can do, read from a JSON file.
//
// SPDX-License-Identifier: GPL-3.0-or-later
//
// A profile lives in resources/machines/<name>.json. The first keys are the header
//   {"format": "fresa-machine", "version": 1, ...}
// and every field below must be present with the right type and range; unknown keys are
// rejected so that a typo ("max_rmp") is never silently ignored. Errors are
// core::InputError naming the file and the JSON path, e.g.
//   "stepcraft.json: spindle.max_rpm: must be greater than min_rpm (3000)".
// JSON syntax errors carry the 1-based line and column.
//
// Conventions (ARCHITECTURE.md "Coordinate conventions"): millimetres and degrees; the
// rotary axis A rotates about machine X, the stock cylinder's axis is the machine X axis
// (seed A.4.1: Stepcraft 2840 with its 4th-axis module). Machine coordinates: X, Y, Z in
// [0, travel] with Z = 0 at the table surface and +Z up.
#pragma once

#include "fresa/gcode/time_estimate.hpp"

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace fresa::machine {

/// One linear axis (X, Y or Z).
struct LinearAxis {
    double travel = 0.0;    ///< usable travel, mm (> 0); machine coordinates run over [0, travel]
    double maxFeed = 0.0;   ///< maximum feed rate, mm/min (> 0); also the rapid rate
    double maxAccel = 0.0;  ///< maximum acceleration, mm/s^2 (> 0)
};

/// The rotary axis A. It always rotates about machine X (ARCHITECTURE.md); the JSON says
/// so explicitly ("about": "x") so that a profile for another kinematics fails loudly.
struct RotaryAxis {
    double maxFeed = 0.0;      ///< maximum angular rate, deg/min (> 0)
    double maxAccel = 0.0;     ///< maximum angular acceleration, deg/s^2 (> 0)
    double centreY = 0.0;      ///< Y of the rotation axis in machine coordinates, mm, within [0, Y travel]
    double centreHeight = 0.0; ///< height of the rotation axis above the table, mm (> 0, < Z travel)
    bool continuous = true;    ///< true when A may turn without limit (no cable wrap), false: range below
    double minAngle = 0.0;     ///< lowest allowed A, degrees (only meaningful when !continuous)
    double maxAngle = 0.0;     ///< highest allowed A, degrees (> minAngle when !continuous)
};

/// The spindle.
struct Spindle {
    double minRpm = 0.0;  ///< lowest stable speed, rev/min (> 0)
    double maxRpm = 0.0;  ///< highest speed, rev/min (> minRpm)
    double powerW = 0.0;  ///< rated power, W (> 0)
};

/// Where the spindle goes for a manual tool change, machine coordinates, mm (inside the travel).
struct ToolChangePosition {
    double x = 0.0;
    double y = 0.0;
    double z = 0.0;
};

/// Everything Fresa knows about one machine. Plain data; see loadProfile for validation.
struct MachineProfile {
    std::string name;         ///< profile id, e.g. "stepcraft-2840-4th-axis" (non-empty)
    std::string description;  ///< human-readable text, may be empty
    std::string units;        ///< the controller's program units; "mm" (only value supported)
    std::string controller;   ///< controller software: "uccnc", "grblhal", "grbl" or "linuxcnc"
    std::string post;         ///< default G-code dialect: "uccnc", "grblhal", "grbl" or "linuxcnc"
    bool controllerToolChange = false; ///< true when the controller executes M6 itself
    LinearAxis x, y, z;       ///< linear axes
    RotaryAxis a;             ///< rotary axis about X
    Spindle spindle;
    ToolChangePosition toolChange;
    std::string notes;        ///< where the numbers come from and what to measure
};

/// The profile's feeds and accelerations as the time estimator's limits (gcode::estimateTime):
/// max rate and acceleration per axis X Y Z A; the other fields keep their defaults.
gcode::MotionLimits motionLimits(const MachineProfile& profile);

/// The controller and post names accepted in a profile.
const std::vector<std::string>& knownControllers();

/// Reads and validates one profile file.
/// \throws core::InputError (file unreadable, JSON syntax with line/column, schema fault with JSON path)
MachineProfile loadProfile(const std::filesystem::path& path);

/// Reads <resourcesDir>/machines/<name>.json and checks that its "name" field equals \p name.
/// \throws core::InputError when there is no such profile (the message lists the available ones)
MachineProfile loadProfileByName(const std::string& name, const std::filesystem::path& resourcesDir);

/// Names (file stems) of the *.json files in \p machinesDir, sorted. Does not load them.
/// A missing directory gives an empty list.
std::vector<std::string> listProfiles(const std::filesystem::path& machinesDir);

/// The resources directory found at run time, in this order:
///  1. the FRESA_RESOURCES environment variable, when set (it must name a directory);
///  2. <exe dir>/../../resources  (build tree: <repo>/build/app/fresa -> <repo>/resources);
///  3. <exe dir>/../share/fresa/resources (installed: <prefix>/bin/fresa).
/// A candidate counts only if it holds a "machines" subdirectory. The executable is
/// /proc/self/exe.
/// \throws core::InputError when none qualifies (the message lists the places tried)
std::filesystem::path resourcesDir();

/// The search of resourcesDir() with its inputs made explicit (for tests):
/// \p envValue is FRESA_RESOURCES (nullopt when unset), \p exePath the executable's path.
std::filesystem::path findResourcesDir(const std::optional<std::string>& envValue,
                                       const std::filesystem::path& exePath);

} // namespace fresa::machine
