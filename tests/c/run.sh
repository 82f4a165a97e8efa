#!/usr/bin/env bash
# Build the maizedem C ABI (static library, release) and run the C test program against it.
#   bash tests/c/run.sh            # from anywhere; honours CARGO_TARGET_DIR (default: target/)
# Exits non-zero if the build, the compilation or any check fails.
set -euo pipefail

root="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
cd "$root"

target="${CARGO_TARGET_DIR:-$root/target}"
case "$target" in /*) ;; *) target="$root/$target" ;; esac

cargo build --release -p maizedem-ffi

lib="$target/release/libmaizedem.a"
if [[ ! -f "$lib" ]]; then
    echo "run.sh: $lib not found after the build" >&2
    exit 1
fi

out="$(mktemp -d)"
trap 'rm -rf "$out"' EXIT

cc="${CC:-gcc}"
"$cc" -std=c11 -Wall -Wextra -Werror -pedantic -I include tests/c/test_ffi.c "$lib" -lpthread -ldl -lm -o "$out/test_ffi"
# C++ must accept the header too (cpp_compat), when a C++ compiler is around.
if command -v g++ >/dev/null 2>&1; then
    printf '#include "maizedem.h"\nint main() { return maizedem_version() == nullptr; }\n' > "$out/cxx.cpp"
    g++ -std=c++11 -Wall -Wextra -Werror -I include "$out/cxx.cpp" "$lib" -lpthread -ldl -lm -o "$out/cxx"
    "$out/cxx"
    echo "ok   header compiles as C++"
fi

mkdir -p "$out/scratch"
"$out/test_ffi" "$root" "$out/scratch"
