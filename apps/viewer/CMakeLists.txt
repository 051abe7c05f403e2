# The GL side of the CLI (`sphcut view`, `sphcut render`): GLFW, libepoxy (the GL loader,
# with EGL for the surfaceless offscreen path), Dear ImGui with its GLFW and OpenGL 3
# backends (Debian ships their sources with libimgui-dev's examples) and stb_image_write.
# The library `sphcut` never depends on any of it. Configured from the top CMakeLists.txt
# only when every package is found.
add_library(sphcut_imgui_backends STATIC ${SPHCUT_IMGUI_BACKENDS}/imgui_impl_glfw.cpp
                                         ${SPHCUT_IMGUI_BACKENDS}/imgui_impl_opengl3.cpp)
target_include_directories(sphcut_imgui_backends SYSTEM PUBLIC ${SPHCUT_IMGUI_BACKENDS_INCLUDE})
target_link_libraries(sphcut_imgui_backends PUBLIC PkgConfig::SPHCUT_GL ${CMAKE_DL_LIBS})
# Debian's ImGui 1.86 GL loader (imgui_impl_opengl3_loader.h) fills a 53-entry array of its
# union GL3WProcs with 54 function pointers: the last write is out of the array's bounds but
# inside the union (its struct member has all 54), so memory is safe and only UBSan's bounds
# check objects. That one check is turned off for these third-party sources; ASan and the
# rest of UBSan stay on, and our own code keeps every check.
if(SPHCUT_SANITIZE)
  target_compile_options(sphcut_imgui_backends PRIVATE -fno-sanitize=bounds)
endif()

add_library(sphcut_render STATIC camera.cpp gl_context.cpp renderer.cpp png.cpp load_source.cpp
                                 render_command.cpp view_command.cpp lit_mesh.cpp blade_mesh.cpp
                                 surfel_splats.cpp viewer_session.cpp)
target_include_directories(sphcut_render PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_include_directories(sphcut_render SYSTEM PRIVATE ${SPHCUT_STB_INCLUDE})
target_link_libraries(sphcut_render PUBLIC sphcut PRIVATE sphcut_imgui_backends PkgConfig::SPHCUT_GL
                                                          sphcut_warnings)
