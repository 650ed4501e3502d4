# cam: 4-axis planning (seed appendix A), toolpaths and jobs (uses machine profiles and
# tools), material-removal simulation.
# Embree stays private: no Embree type appears in a public header, and only
# src/ray_scene.cpp includes it (RayScene is a pimpl). TBB runs the ray batches.
fresa_add_module(cam PUBLIC fresa::core fresa::gcode fresa::machine PRIVATE embree TBB::tbb CGAL::CGAL nlohmann_json::nlohmann_json PkgConfig::libpng)
