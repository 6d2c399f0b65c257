# The fish controller from C in a CMake project: cargo builds the static library and writes
# the headers, CMake links them like any imported library.
#
#   cmake -S examples/c-fish -B build/c-fish && cmake --build build/c-fish
#
# In another project, copy the block between the two markers, set TSOV_CRATE to the crate
# that builds the library (this directory, or one `tsov gen --crate DIR --c-api` wrote) and
# link `tsov::fish`. For a firmware, set TSOV_RUST_TARGET (thumbv7em-none-eabihf for a
# Cortex-M4F) in the toolchain file; no system libraries are linked then.
cmake_minimum_required(VERSION 3.16)
project(tsov_c_fish C)

# ---- tsov: begin ----
set(TSOV_CRATE "${CMAKE_CURRENT_SOURCE_DIR}" CACHE PATH "The Rust crate of the C library")
set(TSOV_RUST_TARGET "" CACHE STRING "Rust target triple (empty: the host)")
set(TSOV_CARGO_TARGET_DIR "${CMAKE_CURRENT_BINARY_DIR}/cargo")
if(TSOV_RUST_TARGET)
  set(TSOV_LIB "${TSOV_CARGO_TARGET_DIR}/${TSOV_RUST_TARGET}/release/libtsov_fish.a")
  set(TSOV_TARGET_FLAG --target ${TSOV_RUST_TARGET})
else()
  set(TSOV_LIB "${TSOV_CARGO_TARGET_DIR}/release/libtsov_fish.a")
  set(TSOV_TARGET_FLAG "")
endif()
# The headers are written by the crate's build script; the directory must exist at configure
# time for the imported target.
file(MAKE_DIRECTORY "${TSOV_CRATE}/include")
add_custom_target(tsov_fish_cargo
  COMMAND ${CMAKE_COMMAND} -E env CARGO_TARGET_DIR=${TSOV_CARGO_TARGET_DIR}
          cargo build --locked --release ${TSOV_TARGET_FLAG}
  WORKING_DIRECTORY "${TSOV_CRATE}"
  BYPRODUCTS "${TSOV_LIB}"
  COMMENT "cargo: building libtsov_fish.a"
  VERBATIM)
add_library(tsov::fish STATIC IMPORTED GLOBAL)
set_target_properties(tsov::fish PROPERTIES
  IMPORTED_LOCATION "${TSOV_LIB}"
  INTERFACE_INCLUDE_DIRECTORIES "${TSOV_CRATE}/include")
add_dependencies(tsov::fish tsov_fish_cargo)
if(NOT TSOV_RUST_TARGET)
  # What the Rust standard library needs on a hosted target.
  set_property(TARGET tsov::fish PROPERTY INTERFACE_LINK_LIBRARIES m pthread dl)
endif()
# ---- tsov: end ----

if(NOT TSOV_RUST_TARGET)
  add_executable(fish main.c)
  add_executable(errors errors.c)
  foreach(program fish errors)
    set_property(TARGET ${program} PROPERTY C_STANDARD 11)
    # The transcript equals the Rust host's only without fused multiply-adds.
    target_compile_options(${program} PRIVATE -ffp-contract=off -Wall -Wextra)
    target_link_libraries(${program} PRIVATE tsov::fish)
  endforeach()
endif()
