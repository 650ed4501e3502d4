// Fresa — the tool library: cutters, their holders, and feeds and speeds per material.
//
// SPDX-License-Identifier: GPL-3.0-or-later
//
// resources/tools/tools.json:
//   {"format": "fresa-tools", "version": 1, "notes": "...", "tools": [ {...}, ... ]}
// Same strictness as machine profiles (profile.hpp): every required key present, typed and
// in range, unknown keys rejected, errors as core::InputError naming the file and the JSON
// path ("tools.json: tools[2].corner_radius: must be less than diameter/2 (1.5)").
//
// The seed's cutters (A.4.1): a 3 mm 2-flute flat for roughing, a 1 mm 2-flute ball for
// finishing. Lengths in mm, speeds in rev/min, chip load in mm per tooth.
// The feed is not stored: feed [mm/min] = rpm x flutes x chip load (see feedRate).
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace fresa::machine {

enum class ToolType { Flat, Ball, Bull };

/// "flat", "ball", "bull".
const char* toolTypeName(ToolType type);

/// Materials a tool may list cutting data for; JSON keys are exactly these names.
/// "pvc", "hardwood", "mdf", "modelling_foam", "aluminium".
const std::vector<std::string>& knownMaterials();

/// Cutting data for one tool in one material.
struct CuttingData {
    double rpm = 0.0;       ///< spindle speed, rev/min (> 0)
    double chipLoad = 0.0;  ///< feed per tooth, mm/tooth (> 0, <= diameter/2)
    double stepdown = 0.0;  ///< suggested axial depth per pass, mm (> 0, <= flute length)
    double stepover = 0.0;  ///< suggested radial step as a fraction of the diameter, (0, 1]
};

struct MaterialCutting {
    std::string material;   ///< one of knownMaterials()
    CuttingData data;
};

/// One cutter in its holder. All lengths in mm.
struct Tool {
    int id = 0;                  ///< tool number (T word), >= 1, unique in the library
    std::string name;            ///< human-readable, non-empty
    ToolType type = ToolType::Flat;
    double diameter = 0.0;       ///< cutting diameter (> 0)
    double cornerRadius = 0.0;   ///< flat: 0; ball: diameter/2 (implied, may be omitted); bull: 0 < r < diameter/2
    double fluteLength = 0.0;    ///< length of the cutting part (> 0, <= stickout)
    double overallLength = 0.0;  ///< total tool length (>= stickout)
    double stickout = 0.0;       ///< length protruding from the holder face (>= flute length, <= overall length)
    double shankDiameter = 0.0;  ///< (> 0)
    int flutes = 2;              ///< number of flutes, 1..8
    double holderDiameter = 0.0; ///< largest diameter of collet nut/holder below the spindle (>= shank diameter)
    double holderLength = 0.0;   ///< holder length below the spindle nose, mm (> 0)
    std::vector<MaterialCutting> cutting; ///< sorted by material name (JSON object order is not kept), each at most once

    /// Cutting data for \p material, or nullptr if the tool lists none.
    const CuttingData* cuttingFor(const std::string& material) const;
};

struct ToolLibrary {
    std::vector<Tool> tools; ///< in file order
    std::string notes;       ///< where the numbers come from

    /// The tool with this id, or nullptr.
    const Tool* find(int id) const;
};

/// feed [mm/min] = rpm [rev/min] x flutes x chip load [mm/tooth].
double feedRate(const Tool& tool, const CuttingData& data);

/// Reads and validates a tool library file.
/// \throws core::InputError (file unreadable, JSON syntax with line/column, schema fault with JSON path)
ToolLibrary loadToolLibrary(const std::filesystem::path& path);

/// The library as tools.json text (the format above, keys in a stable order, numbers in their
/// shortest exact form): what saveToolLibrary writes and loadToolLibrary reads back equal.
std::string toolLibraryJson(const ToolLibrary& library);

/// Writes `library` to `path` atomically, after checking it with loadToolLibrary's own rules
/// on the text about to be written: a library the loader would refuse is never written.
/// \throws core::InputError naming `path` and the JSON path of the fault (nothing written),
///         core::OutputError when the file cannot be written.
void saveToolLibrary(const ToolLibrary& library, const std::filesystem::path& path);

} // namespace fresa::machine
