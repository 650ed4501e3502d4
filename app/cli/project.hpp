// Fresa — the `.fresa` project file: which model, every parameter, and where the results are.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// A project is one JSON file, versioned (`"format": "fresa-project", "version": 1`), with
// stable key order so that saving an unchanged project gives the same bytes:
//
//   {
//     "format": "fresa-project", "version": 1,
//     "model": {"path": "kitten.obj", "sha256": "...",       // path relative to the project
//               "units": "cm"},                               // the user's units choice ("" none)
//     "plan": {"parameters": {"stock-diameter": "72", ...}},  // every plan parameter, as text
//     "toolpaths": {"machine": "stepcraft-2840", "post": "", "parameters": {...}},
//     "workspace": "toolpaths",
//     "results": {"folder": "kitten.fresa.d", "plan": true, "job": true,
//                 "plan_parameters": {...}, "machine": "...", "post": "...",
//                 "job_parameters": {...}, "plan_fingerprint": "...", "job_fingerprint": "...",
//                 "verify": true, "verify_fingerprint": "..."}
//   }
//
// The panels' parameters and the parameters the results were made with are kept apart: a
// user may have changed a value after planning without planning again, and both states
// come back as they were.
//
// The results themselves live in the folder beside the project (`<name>.fresa.d/`): the plan
// folder (`plan/`, as `fresa plan -o` writes it) and the job folder (`job/`, as `fresa job -o`
// writes it, with its own `plan/`) and the verification of that job (`verify/`, as `fresa
// verify JOB -o` writes it: verify.json, simulated.stl, deviation.ply, report.html). The CLI
// and the Machine workspace use those folders as they are. On open the app recomputes the plan and the toolpaths from the results'
// parameters (planning and CAM are deterministic) and compares their fingerprints (the
// sha256 of plan.json / job.json without the file names, which move with the project) with
// the saved ones: equal means the same state as saved; different (another Fresa version, an
// edited model) is reported, and the recomputed results are what is shown. The verification
// is read back instead (cam::readVerifyReport; simulating again would take a minute on a
// kitten), and only when the job came back the same: its fingerprint is the sha256 of
// verify.json, which names its parameters; a verification of another job is dropped, with a
// note. Why not read
// the results back instead: the in-memory plan holds per-direction visibility, saliency and
// the rest-machining state (hundreds of MB on a kitten) that the result folders do not keep.
//
// Paths in the file use '/' and are relative to the project's folder when the target is
// below it or beside it; an absolute path otherwise.
#pragma once

#include <filesystem>
#include <map>
#include <string>

namespace fresa::app {

inline constexpr int projectVersion = 1;

struct Project {
    std::filesystem::path model;     ///< absolute path of the model file
    std::string modelSha256;         ///< of the model's bytes when saved ("" unknown)
    std::string units;               ///< the units chosen for a file without any (core::unitName), "" none
    std::map<std::string, std::string> planParameters;  ///< flag name -> value text
    std::string machine;             ///< machine profile name ("" default)
    std::string post;                ///< post dialect name ("" the machine's own)
    std::map<std::string, std::string> jobParameters;   ///< flag name -> value text
    std::string workspace;           ///< "model", "plan", "toolpaths", "simulate", "machine"
    // The results (see the top of the file).
    bool hasPlan = false;            ///< the results folder holds plan/ (or job/plan/)
    bool hasJob = false;             ///< the results folder holds job/ (implies hasPlan)
    std::map<std::string, std::string> resultPlanParameters;  ///< what the plan ran with
    std::string resultMachine, resultPost;                    ///< what the job ran with
    std::map<std::string, std::string> resultJobParameters;
    std::string planFingerprint;     ///< sha256 of the plan.json text without file names
    std::string jobFingerprint;      ///< sha256 of the job.json text without file names
    bool hasVerify = false;          ///< the results folder holds verify/ (implies hasJob)
    std::string verifyFingerprint;   ///< sha256 of verify/verify.json
};

/// The results folder of a project file: "<dir>/<file name>.d" ("kitten.fresa.d").
std::filesystem::path projectResultsDir(const std::filesystem::path& projectFile);

/// The project file's text (deterministic). `projectFile` decides the relative paths.
std::string projectJson(const Project& project, const std::filesystem::path& projectFile);

/// Parses a project file's text. Throws core::InputError naming `projectFile` and the field
/// for malformed JSON, another format, a newer version ("made by a newer Fresa"), a missing
/// or wrongly typed field, or a parameter value that is not text.
Project parseProject(const std::string& text, const std::filesystem::path& projectFile);

/// Reads and parses a project file (core::InputError when it cannot be read).
Project readProject(const std::filesystem::path& projectFile);

/// Writes the project file atomically (temp file + rename). Throws core::OutputError.
void writeProject(const Project& project, const std::filesystem::path& projectFile);

} // namespace fresa::app
