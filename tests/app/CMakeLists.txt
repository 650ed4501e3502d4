# GUI tests, owned by the app shell. SPDX-License-Identifier: GPL-3.0-or-later
#
# 1. fresa_app_tests (GoogleTest, no display needed: Qt's offscreen platform): the
#    core::Mesh <-> vtkPolyData adapter, the worker-thread loader, the generated Plan
#    panel and the plan worker.
# 2. fresa_gui_check: end-to-end runs of `fresa gui --screenshot` under xvfb-run that
#    inspect the PNG (not blank, model visible, problem highlighting visible) and the
#    error path (exit 1, no PNG); the Plan workspace run with `--workspace plan --run
#    --plan-set NAME=VALUE` (chart colours visible; a failing plan exits 1), and the
#    Toolpaths workspace's scripted screenshot. Skipped (code 77) when the model is absent.

file(GLOB FRESA_APP_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
add_executable(fresa_app_tests ${FRESA_APP_TEST_SOURCES})
target_link_libraries(fresa_app_tests PRIVATE fresa_test_support fresa_gui)
add_dependencies(fresa_app_tests fresa)
fresa_target_warnings(fresa_app_tests)
gtest_discover_tests(fresa_app_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300)

# 3. fresa_gui_workflow_tests (GoogleTest with the real window, needs a display: run under
#    xvfb-run below): the Plan workspace's plan / cancel / stale-model flow, undo, and the
#    project save / reopen round trip, and the end-to-end open -> plan -> toolpaths ->
#    simulate -> stream flow.
add_executable(fresa_gui_workflow_tests ${CMAKE_CURRENT_SOURCE_DIR}/main_window_gui.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/project_gui.cpp ${CMAKE_CURRENT_SOURCE_DIR}/workflow_gui.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/compose_gui.cpp)
target_link_libraries(fresa_gui_workflow_tests PRIVATE fresa_test_support fresa_gui)
fresa_target_warnings(fresa_gui_workflow_tests)
vtk_module_autoinit(TARGETS fresa_gui_workflow_tests MODULES ${VTK_LIBRARIES})

add_executable(fresa_gui_check ${CMAKE_CURRENT_SOURCE_DIR}/gui_check.cpp)
# fresa::cam for cam::chartColor: the plan check looks for the charts' own colours.
target_link_libraries(fresa_gui_check PRIVATE Qt5::Gui fresa::cam)
add_dependencies(fresa_gui_check fresa)
fresa_target_warnings(fresa_gui_check)

find_program(FRESA_XVFB_RUN xvfb-run)
if(NOT FRESA_XVFB_RUN)
  message(STATUS "xvfb-run not found (Debian package xvfb): the GUI screenshot tests are not added")
  return()
endif()

set(xvfb ${FRESA_XVFB_RUN} -a -s "-screen 0 1600x1000x24")
set(check $<TARGET_FILE:fresa_gui_check>)
set(fresa $<TARGET_FILE:fresa>)
set(kitten ${PROJECT_SOURCE_DIR}/../shared/data/meshes/kitten.obj)
set(out ${CMAKE_CURRENT_BINARY_DIR}/gui-out)

add_test(NAME app.gui.screenshot_kitten COMMAND ${xvfb} ${check} screenshot ${fresa} ${kitten} ${out}/kitten)
add_test(NAME app.gui.highlights_holes COMMAND ${xvfb} ${check} holes ${fresa} ${kitten} ${out}/holes)
add_test(NAME app.gui.unreadable_file COMMAND ${xvfb} ${check} unreadable ${fresa} ${out}/unreadable)
add_test(NAME app.gui.screenshot_demo
  COMMAND ${xvfb} ${check} demo ${fresa} ${PROJECT_SOURCE_DIR}/resources/demo ${out}/demo)
set(moai ${PROJECT_SOURCE_DIR}/../shared/data/meshes/moai.obj)
add_test(NAME app.gui.plan_moai COMMAND ${xvfb} ${check} plan ${fresa} ${moai} ${out}/plan)
add_test(NAME app.gui.plan_workflow COMMAND ${xvfb} $<TARGET_FILE:fresa_gui_workflow_tests>)
# The Toolpaths workspace's scripted screenshot (it skips without a display in the
# offscreen run of fresa_app_tests above).
add_test(NAME app.gui.toolpaths_screenshot
  COMMAND ${xvfb} $<TARGET_FILE:fresa_app_tests> --gtest_filter=ToolpathsWorkspace.ScriptedScreenshot*)
add_test(NAME app.gui.simulate_screenshot
  COMMAND ${xvfb} $<TARGET_FILE:fresa_app_tests> --gtest_filter=SimulatePanel.Screenshot*)
add_test(NAME app.gui.model_workspace_screenshots
  COMMAND ${xvfb} $<TARGET_FILE:fresa_app_tests>
          --gtest_filter=ModelWorkspace.Screenshot*:SaliencyBrush.PaintingThroughTheView*)
set_tests_properties(app.gui.screenshot_kitten app.gui.highlights_holes app.gui.unreadable_file
                     app.gui.screenshot_demo app.gui.plan_moai app.gui.plan_workflow
                     app.gui.toolpaths_screenshot app.gui.simulate_screenshot
                     app.gui.model_workspace_screenshots PROPERTIES
  SKIP_RETURN_CODE 77
  TIMEOUT 180
  # Mesa's llvmpipe under Xvfb: software GL 4.5 core, enough for VTK's 3.2 core profile.
  ENVIRONMENT "LIBGL_ALWAYS_SOFTWARE=1;QT_QPA_PLATFORM=xcb"
  # Each run may start its own X server; a serial run keeps 2-core machines responsive.
  RUN_SERIAL TRUE)
# The workflow binary plans and makes toolpaths several times (undo, the project round trip).
set_tests_properties(app.gui.plan_workflow PROPERTIES TIMEOUT 600)
