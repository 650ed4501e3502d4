# Every library Fresa uses, found as imported targets (Debian 12 packages; see
# scripts/setup.sh). Traps are documented in ../shared/docs/ARCHITECTURE.md.

# Eigen: use its config (VTK ships a FindEigen3 module that defines no target).
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(TBB REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(CGAL 5.5 REQUIRED)
find_package(Boost 1.74 REQUIRED COMPONENTS iostreams)
find_package(embree 3 REQUIRED)
find_package(OpenSSL REQUIRED COMPONENTS Crypto)

# OpenVDB ships a Find module in a non-standard place.
list(APPEND CMAKE_MODULE_PATH /usr/lib/x86_64-linux-gnu/cmake/OpenVDB)
find_package(OpenVDB 10 REQUIRED)

# Rigged characters (composer): assimp for FBX/X/Collada, tinygltf for glTF. Link
# TinyGLTF::TinyGLTF before assimp::assimp (see composer/CMakeLists.txt: libdraco exports
# an incompatible tinygltf).
find_package(assimp 5 REQUIRED CONFIG)
find_package(TinyGLTF REQUIRED CONFIG)  # its version file accepts only an exact request

find_package(PkgConfig REQUIRED)
pkg_check_modules(libserialport REQUIRED IMPORTED_TARGET libserialport)
pkg_check_modules(libzip REQUIRED IMPORTED_TARGET libzip)
pkg_check_modules(tinyxml2 REQUIRED IMPORTED_TARGET tinyxml2)
pkg_check_modules(libpng REQUIRED IMPORTED_TARGET libpng)  # verify report pictures (cam)

if(FRESA_BUILD_GUI)
  find_package(Qt5 5.15 REQUIRED COMPONENTS Widgets OpenGL Test)
  # VTK's MPI-enabled config needs MPI::MPI_C before find_package(VTK).
  find_package(MPI COMPONENTS C)
  find_package(VTK 9.1 REQUIRED COMPONENTS
    GUISupportQt RenderingOpenGL2 InteractionStyle RenderingFreeType RenderingAnnotation
    IOImage FiltersCore FiltersSources CommonColor)
endif()

if(FRESA_BUILD_TESTS)
  find_package(GTest REQUIRED)
  find_package(benchmark QUIET)
endif()
