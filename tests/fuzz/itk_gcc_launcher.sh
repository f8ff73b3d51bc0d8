#!/usr/bin/env bash
# Compiler launcher of the fuzz build (CMAKE_CXX_COMPILER_LAUNCHER). Debian's ITK 5.2 headers
# accept only GCC (itk_compiler_detection.h: "Unsupported compiler" under clang), so the sources
# that include ITK are compiled by g++, without sanitizers or coverage (GCC's ASan runtime cannot
# share a process with clang's). Everything else goes to the compiler CMake chose.
compiler=$1
shift
case " $* " in
  *volume_io_itk.cpp*)
    args=()
    for a in "$@"; do
      case $a in
        -fsanitize*|-fno-sanitize*) ;;
        *) args+=("$a") ;;
      esac
    done
    exec g++ "${args[@]}"
    ;;
  *) exec "$compiler" "$@" ;;
esac
