#!/usr/bin/env bash
# build_liggghts_source.sh -- the "source-tree route".
#
# Builds a complete LIGGGHTS-PUBLIC 3.8.0 executable with the liggghts-bpm
# style files (src_plugin/*.cpp, src_plugin/*.h -- NOT src_plugin/plugin/)
# compiled into the source tree, using LIGGGHTS' own make system
# ("make auto" with a generated MAKE/Makefile.user), Open MPI (mpicxx) and
# ccache when available.  This is how cluster users build LIGGGHTS.
#
# Usage:
#   tools/build_liggghts_source.sh [--tarball FILE | --source-dir DIR]
#                                  [--build-dir DIR] [--jobs N] [--no-styles]
#
#   --tarball FILE     Debian orig tarball liggghts_3.8.0+repack1.orig.tar.xz
#   --source-dir DIR   unpacked LIGGGHTS-PUBLIC-3.8.0 tree (read-only; copied)
#   (neither)          fetch the orig tarball with "apt-get source" into
#                      ${XDG_CACHE_HOME:-$HOME/.cache}/liggghts-bpm/
#   --build-dir DIR    default: <repo>/build/liggghts-src
#   --jobs N           default: nproc
#   --no-styles        plain LIGGGHTS build, no style files (warms ccache)
#                      (same as LIGGGHTS_BPM_NO_STYLES=1)
#
# Result: <build-dir>/LIGGGHTS-PUBLIC-3.8.0/src/lmp_auto, symlinked as
#         <build-dir>/liggghts-bpm-src
#
# Environment: CCACHE_DIR (default ${XDG_CACHE_HOME:-$HOME/.cache}/liggghts-bpm/ccache),
#              CCACHE_MAXSIZE (default 2G), LIGGGHTS_BPM_NO_CCACHE=1 to disable ccache.

set -euo pipefail

START_SECONDS=$SECONDS
PROG=$(basename "$0")
SCRIPT_DIR=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
REPO_ROOT=$(cd "$SCRIPT_DIR/.." && pwd)

TARBALL_NAME="liggghts_3.8.0+repack1.orig.tar.xz"
TREE_NAME="LIGGGHTS-PUBLIC-3.8.0"
CACHE_ROOT="${XDG_CACHE_HOME:-$HOME/.cache}/liggghts-bpm"
DEBIAN_PKGS="g++ libopenmpi-dev openmpi-bin make ccache xz-utils dpkg-dev"

log()  { printf '[%s] %s\n' "$PROG" "$*"; }
warn() { printf '[%s] WARNING: %s\n' "$PROG" "$*" >&2; }
die()  { printf '[%s] ERROR: %s\n' "$PROG" "$*" >&2; exit 1; }

usage() { sed -n '2,27p' "${BASH_SOURCE[0]}" | sed 's/^# \{0,1\}//'; }

abspath() {  # abspath PATH -> absolute path (PATH need not exist)
    case "$1" in
        /*) printf '%s\n' "$1" ;;
        *)  printf '%s\n' "$PWD/$1" ;;
    esac
}

# ---------------------------------------------------------------- arguments
TARBALL=""
SOURCE_DIR=""
BUILD_DIR="$REPO_ROOT/build/liggghts-src"
JOBS=""
NO_STYLES="${LIGGGHTS_BPM_NO_STYLES:-0}"

while [ $# -gt 0 ]; do
    case "$1" in
        --tarball)      [ $# -ge 2 ] || die "--tarball needs an argument"; TARBALL=$(abspath "$2"); shift 2 ;;
        --tarball=*)    TARBALL=$(abspath "${1#*=}"); shift ;;
        --source-dir)   [ $# -ge 2 ] || die "--source-dir needs an argument"; SOURCE_DIR=$(abspath "$2"); shift 2 ;;
        --source-dir=*) SOURCE_DIR=$(abspath "${1#*=}"); shift ;;
        --build-dir)    [ $# -ge 2 ] || die "--build-dir needs an argument"; BUILD_DIR=$(abspath "$2"); shift 2 ;;
        --build-dir=*)  BUILD_DIR=$(abspath "${1#*=}"); shift ;;
        --jobs|-j)      [ $# -ge 2 ] || die "--jobs needs an argument"; JOBS="$2"; shift 2 ;;
        --jobs=*)       JOBS="${1#*=}"; shift ;;
        --no-styles)    NO_STYLES=1; shift ;;
        -h|--help)      usage; exit 0 ;;
        *)              usage >&2; die "unknown argument: $1" ;;
    esac
done

[ -n "$TARBALL" ] && [ -n "$SOURCE_DIR" ] && die "give either --tarball or --source-dir, not both"
[ -n "$JOBS" ] || JOBS=$(nproc 2>/dev/null || echo 1)
case "$JOBS" in ''|*[!0-9]*|0) die "--jobs must be a positive integer (got '$JOBS')" ;; esac
case "$NO_STYLES" in 1|yes|true|on) NO_STYLES=1 ;; *) NO_STYLES=0 ;; esac
# validate the inputs before anything in the build dir is touched
if [ -n "$TARBALL" ]; then
    [ -f "$TARBALL" ] || die "tarball not found: $TARBALL"
fi
if [ -n "$SOURCE_DIR" ]; then
    [ -f "$SOURCE_DIR/src/Makefile" ] && [ -f "$SOURCE_DIR/src/lammps.cpp" ] \
        || die "$SOURCE_DIR does not look like a LIGGGHTS source tree (no src/Makefile, src/lammps.cpp)"
fi

# ------------------------------------------------------------ prerequisites
missing=()
for tool in g++ mpicxx make tar xz; do
    command -v "$tool" >/dev/null 2>&1 || missing+=("$tool")
done
if [ ${#missing[@]} -gt 0 ]; then
    die "missing tools: ${missing[*]}.
    This script installs nothing itself. On Debian/Ubuntu install:
        apt-get install $DEBIAN_PKGS"
fi

# ------------------------------------------------------- obtain the sources
deb_src_bookworm_configured() {
    # apt-get indextargets lists every configured index, whatever the file
    # format (one-line .list or deb822 .sources) -- no parsing of our own.
    apt-get indextargets --format '$(URI)' "Created-By: Sources" 2>/dev/null \
        | grep -q '/dists/bookworm/main/source/Sources'
}

as_root() {
    if [ "$(id -u)" -eq 0 ]; then "$@"
    elif command -v sudo >/dev/null 2>&1; then sudo "$@"
    else die "need root (or sudo) to run: $*"
    fi
}

fetch_tarball() {
    local cache="$CACHE_ROOT"
    mkdir -p "$cache"
    if [ -s "$cache/$TARBALL_NAME" ]; then
        log "using cached tarball $cache/$TARBALL_NAME" >&2
        printf '%s\n' "$cache/$TARBALL_NAME"
        return
    fi
    command -v apt-get >/dev/null 2>&1 || die "no --tarball/--source-dir given and apt-get is not available"
    command -v dpkg-source >/dev/null 2>&1 || warn "dpkg-dev (dpkg-source) not installed; 'apt-get source --download-only' may still work"
    if deb_src_bookworm_configured; then
        log "a deb-src entry for bookworm main is already configured" >&2
    else
        local f=/etc/apt/sources.list.d/liggghts-bpm-src.sources
        log "adding deb-src entry for Debian bookworm main: $f" >&2
        printf '%s\n' \
            "Types: deb-src" \
            "URIs: http://deb.debian.org/debian" \
            "Suites: bookworm" \
            "Components: main" \
            "Signed-By: /usr/share/keyrings/debian-archive-keyring.gpg" \
            | as_root tee "$f" >/dev/null
    fi
    log "apt-get update" >&2
    as_root apt-get update >&2 || warn "apt-get update exited non-zero (continuing)"
    log "apt-get source --download-only liggghts (in $cache)" >&2
    # The .debian.tar.xz currently 404s, so apt-get exits non-zero even when
    # the orig tarball arrived: check for the file, not the exit status.
    ( cd "$cache" && apt-get source --download-only liggghts ) >&2 \
        || warn "apt-get source exited non-zero (expected: the .debian.tar.xz 404s); checking for the orig tarball"
    [ -s "$cache/$TARBALL_NAME" ] || die "could not obtain $TARBALL_NAME into $cache"
    printf '%s\n' "$cache/$TARBALL_NAME"
}

mkdir -p "$BUILD_DIR"
TREE="$BUILD_DIR/$TREE_NAME"
SRC="$TREE/src"

# Always start from a pristine tree: reproducible, and ccache makes it cheap.
if [ -e "$TREE" ]; then
    log "removing previous tree $TREE"
    rm -rf "$TREE"
fi

if [ -n "$SOURCE_DIR" ]; then
    [ -f "$SOURCE_DIR/src/Makefile" ] && [ -f "$SOURCE_DIR/src/lammps.cpp" ] \
        || die "$SOURCE_DIR does not look like a LIGGGHTS source tree (no src/Makefile, src/lammps.cpp)"
    log "copying source tree $SOURCE_DIR -> $TREE"
    mkdir -p "$TREE"
    # copy the contents; the original is never modified
    cp -R "$SOURCE_DIR/." "$TREE/"
    chmod -R u+w "$TREE"
    # drop build products that may exist in a used tree
    rm -rf "$TREE"/src/Obj_* "$TREE"/src/lmp_* "$TREE"/src/MAKE/Makefile.auto.options* "$TREE"/src/MAKE/Makefile.user
else
    if [ -z "$TARBALL" ]; then
        TARBALL=$(fetch_tarball)
    fi
    [ -f "$TARBALL" ] || die "tarball not found: $TARBALL"
    log "unpacking $TARBALL -> $BUILD_DIR"
    top=$(tar -tJf "$TARBALL" | head -n 1 | cut -d/ -f1) || true
    [ "$top" = "$TREE_NAME" ] || die "unexpected top-level directory '$top' in $TARBALL (expected $TREE_NAME)"
    tar -xJf "$TARBALL" -C "$BUILD_DIR"
fi
[ -f "$SRC/lammps.cpp" ] || die "no $SRC/lammps.cpp after unpacking"

# ---------------------------------------------------- g++ 12 / no-VTK fixes
# Each fix: already fixed -> skip; broken pattern present -> fix and verify;
# neither -> fail loudly (the source is not what we expect).

fix_utils_h() {
    local f="$SRC/utils.h"
    local bad='return static_cast< std::ostringstream & >(( std::ostringstream() << std::dec << a ) ).str();'
    if grep -q 'liggghts-bpm: g++ 12 fix' "$f"; then
        log "utils.h: already fixed"; return
    fi
    grep -qF "$bad" "$f" || die "utils.h: pattern for int_to_string not found -- source differs from LIGGGHTS 3.8.0"
    # replace the one-line body with a named std::ostringstream
    sed -i 's|^\( *\)return static_cast< std::ostringstream & >(( std::ostringstream() << std::dec << a ) ).str();|\1// liggghts-bpm: g++ 12 fix (no static_cast of an rvalue ostringstream)\n\1std::ostringstream oss;\n\1oss << std::dec << a;\n\1return oss.str();|' "$f"
    grep -qF "$bad" "$f" && die "utils.h: fix did not apply"
    grep -q '^ *std::ostringstream oss;$' "$f" || die "utils.h: fix did not apply"
    log "utils.h: int_to_string rewritten with a named std::ostringstream"
}

fix_finish_cpp() {
    local f="$SRC/finish.cpp"
    local bad='if (neighbor->lists[m]->numneigh > 0) {'
    local good='if (neighbor->lists[m]->numneigh != NULL) {'
    if grep -qF "$good" "$f"; then
        log "finish.cpp: already fixed"; return
    fi
    [ "$(grep -cF "$bad" "$f")" -eq 1 ] || die "finish.cpp: expected exactly one '$bad' -- source differs from LIGGGHTS 3.8.0"
    sed -i 's|if (neighbor->lists\[m\]->numneigh > 0) {|if (neighbor->lists[m]->numneigh != NULL) {|' "$f"
    grep -qF "$good" "$f" || die "finish.cpp: fix did not apply"
    log "finish.cpp: pointer comparison '> 0' -> '!= NULL'"
}

remove_vtk_only_files() {
    # dump_mesh_vtk.{cpp,h} are the only sources that use VTK without an
    # "#ifdef LAMMPS_VTK" guard (the header registers DumpStyle(mesh/vtk) and
    # includes <vtk*.h> unconditionally).  All other *_vtk/*_vtm files are
    # guarded and compile to nothing with USE_VTK="OFF".
    local f
    for f in dump_mesh_vtk.cpp dump_mesh_vtk.h; do
        rm -f "$SRC/$f"
    done
    # safety net: any remaining unguarded VTK include would break the build
    local offenders=()
    for f in "$SRC"/*.cpp "$SRC"/*.h; do
        if grep -q '^#include <vtk' "$f" && ! grep -q 'LAMMPS_VTK' "$f"; then
            offenders+=("$(basename "$f")")
        fi
    done
    [ ${#offenders[@]} -eq 0 ] || die "unguarded VTK includes in: ${offenders[*]}"
    log "removed dump_mesh_vtk.{cpp,h} (VTK-only, unguarded)"
}

fix_makefile_auto() {
    local f="$SRC/MAKE/Makefile.auto"
    # (a) GNU make >= 4.3 no longer strips the backslash of "\#" inside a
    # function call, so Makefile.auto's probes $(shell echo '\#include <mpi.h>
    # ...') write "\#include" and every probe misfires (Open MPI is then taken
    # for MPICH and -lmpich -lmpichcxx is linked).  A variable holding "#"
    # works with every make version.
    if grep -q '^LIGGGHTS_BPM_HASH := ' "$f"; then
        log "Makefile.auto: '\\#' probes already fixed"
    else
        local n
        n=$(grep -c '\\#' "$f" || true)
        [ "$n" -gt 0 ] || die "Makefile.auto: no '\\#' probes found -- source differs from LIGGGHTS 3.8.0"
        sed -i 's/\\#/$(LIGGGHTS_BPM_HASH)/g' "$f"
        sed -i '1i # liggghts-bpm: "\\#" inside $(shell ...) breaks with GNU make >= 4.3\nLIGGGHTS_BPM_HASH := \\#' "$f"
        grep -q '\\#include' "$f" && die "Makefile.auto: '\\#' fix did not apply"
        grep -qx 'LIGGGHTS_BPM_HASH := \\#' "$f" || die "Makefile.auto: '\\#' fix did not apply"
        log "Makefile.auto: $n '\\#' probe lines made GNU make 4.3 safe"
    fi
    # (b) EXTRA_RPATH = -Wl,<rpaths of the -L dirs>: with no -L dir at all
    # (no VTK, system MPI) this is a bare "-Wl," and ld fails with
    # "cannot find : No such file or directory".  Emit it only when non-empty.
    if grep -q '^LIGGGHTS_BPM_RPATHS = ' "$f"; then
        log "Makefile.auto: EXTRA_RPATH already fixed"
    else
        [ "$(grep -c '^EXTRA_RPATH = -Wl,\$(shell .*)$' "$f")" -eq 1 ] \
            || die "Makefile.auto: EXTRA_RPATH line not found -- source differs from LIGGGHTS 3.8.0"
        sed -i '1i LIGGGHTS_BPM_COMMA := ,' "$f"
        sed -i 's/^EXTRA_RPATH = -Wl,\$(shell \(.*\))$/# liggghts-bpm: no bare "-Wl," when there are no rpaths (breaks ld)\nLIGGGHTS_BPM_RPATHS = $(shell \1)\nEXTRA_RPATH = $(if $(strip $(LIGGGHTS_BPM_RPATHS)),-Wl$(LIGGGHTS_BPM_COMMA)$(LIGGGHTS_BPM_RPATHS))/' "$f"
        grep -q '^EXTRA_RPATH = \$(if \$(strip \$(LIGGGHTS_BPM_RPATHS))' "$f" \
            && grep -q '^LIGGGHTS_BPM_COMMA := ,$' "$f" \
            || die "Makefile.auto: EXTRA_RPATH fix did not apply"
        log "Makefile.auto: EXTRA_RPATH no longer a bare '-Wl,' without rpaths"
    fi
}

fix_utils_h
fix_finish_cpp
fix_makefile_auto
remove_vtk_only_files

# ----------------------------------------------------------- style files
STYLE_FILES=()
if [ "$NO_STYLES" = 1 ]; then
    log "--no-styles: building plain LIGGGHTS (no liggghts-bpm style files)"
else
    shopt -s nullglob
    STYLE_FILES=("$REPO_ROOT"/src_plugin/*.cpp "$REPO_ROOT"/src_plugin/*.h)
    shopt -u nullglob
    [ ${#STYLE_FILES[@]} -gt 0 ] || die "no style files in $REPO_ROOT/src_plugin/ (use --no-styles for a plain build)"
    for f in "${STYLE_FILES[@]}"; do
        b=$(basename "$f")
        [ -e "$SRC/$b" ] && warn "style file $b replaces the LIGGGHTS file of the same name"
        cp "$f" "$SRC/$b"
    done
    log "copied ${#STYLE_FILES[@]} style files from src_plugin/ into src/ (src_plugin/plugin/ excluded)"
fi

# ------------------------------------------------------------ Makefile.user
cat > "$SRC/MAKE/Makefile.user" <<'EOF'
# Generated by liggghts-bpm tools/build_liggghts_source.sh -- no VTK, no JPEG.
USE_MPI = "ON"
USE_CATALYST = "OFF"
USE_VTK = "OFF"
USE_SUPERQUADRICS = "OFF"
USE_JPG = "OFF"
USE_FPIC = "ON"
USE_DEBUG = "OFF"
USE_PROFILE = "OFF"
USE_CONVEX = "OFF"
USE_GZIP = "OFF"
USE_XDR = "OFF"
USE_MFEM = "OFF"
BUILD_LIBRARIES = "NONE"
MPICXX_USR = mpicxx
# Version of Makefile.user (do not delete the following line)
MAKEFILE_USER_VERSION = "1.4"
EOF

# ------------------------------------------------------------------ ccache
# mpicxx runs "g++" from PATH, so a directory with g++/c++ symlinks to ccache
# in front of PATH puts ccache under the MPI wrapper (masquerade mode).
if [ "${LIGGGHTS_BPM_NO_CCACHE:-0}" != 1 ] && command -v ccache >/dev/null 2>&1; then
    CCACHE_BIN=$(command -v ccache)
    WRAP="$BUILD_DIR/.ccache-bin"
    mkdir -p "$WRAP"
    for c in g++ c++ gcc cc; do ln -sfn "$CCACHE_BIN" "$WRAP/$c"; done
    export PATH="$WRAP:$PATH"
    export CCACHE_DIR="${CCACHE_DIR:-$CACHE_ROOT/ccache}"
    mkdir -p "$CCACHE_DIR"
    # env var, not "ccache -M": never rewrites the limit of a shared cache
    export CCACHE_MAXSIZE="${CCACHE_MAXSIZE:-2G}"
    # the source tree moves between builds; compile commands use relative paths
    export CCACHE_BASEDIR="$BUILD_DIR"
    # per-build statistics without touching the cache's global counters
    export CCACHE_STATSLOG="$BUILD_DIR/ccache-stats.log"
    rm -f "$CCACHE_STATSLOG"
    USE_CCACHE=1
    log "ccache enabled (CCACHE_DIR=$CCACHE_DIR, max size $CCACHE_MAXSIZE)"
else
    USE_CCACHE=0
    log "ccache not used (not installed or LIGGGHTS_BPM_NO_CCACHE=1; apt-get install ccache for fast rebuilds)"
fi

# ------------------------------------------------------------------- build
BUILD_LOG="$BUILD_DIR/make.log"
log "building: (cd $SRC && make -j $JOBS auto), log: $BUILD_LOG"
MAKE_START=$SECONDS
set +e
( cd "$SRC" && make -j "$JOBS" auto ) > "$BUILD_LOG" 2>&1
rc=$?
set -e
MAKE_ELAPSED=$((SECONDS - MAKE_START))
if [ $rc -ne 0 ] || [ ! -x "$SRC/lmp_auto" ]; then
    echo "----- compiler errors (from $BUILD_LOG) -----" >&2
    grep -E -B2 -A6 'error:|Error [0-9]|\*\*\*' "$BUILD_LOG" | head -n 120 >&2 || tail -n 60 "$BUILD_LOG" >&2
    echo "-----" >&2
    die "make auto failed (exit $rc) after ${MAKE_ELAPSED}s; full log: $BUILD_LOG"
fi
if [ "$USE_CCACHE" = 1 ]; then
    log "ccache statistics for this build:"
    ccache --show-log-stats 2>/dev/null | grep -Ei 'hit|miss' | sed 's/^/    /' || true
fi

EXE="$SRC/lmp_auto"
LINK="$BUILD_DIR/liggghts-bpm-src"
ln -sfn "$EXE" "$LINK"

# ------------------------------------------------------------------ verify
# 1) every style declared in the copied headers is compiled in (nm -C)
# 2) the executable runs a tiny deck that instantiates bond_style
#    musen/elastic (harmonic for --no-styles)
VERIFY_DIR=$(mktemp -d "${TMPDIR:-/tmp}/liggghts-bpm-verify.XXXXXX")
trap 'rm -rf "$VERIFY_DIR"' EXIT

if [ "$NO_STYLES" = 0 ]; then
    command -v nm >/dev/null 2>&1 || die "nm (binutils) is needed to verify the styles"
    nm -C "$EXE" > "$VERIFY_DIR/nm.out" 2>/dev/null || die "nm failed on $EXE"
    declared=0
    for f in "${STYLE_FILES[@]}"; do
        case "$f" in *.h) ;; *) continue ;; esac
        while read -r kind name cls; do
            [ -n "$cls" ] || continue
            declared=$((declared + 1))
            grep -q "${cls}::" "$VERIFY_DIR/nm.out" \
                || die "$kind style '$name' (class $cls, from $(basename "$f")) is NOT in $EXE"
            log "verified: $kind style '$name' -> $cls is compiled in"
        done < <(sed -n 's/^[[:space:]]*\([A-Za-z]*\)Style([[:space:]]*\([^,[:space:]]*\)[[:space:]]*,[[:space:]]*\([A-Za-z_][A-Za-z0-9_]*\)[[:space:]]*).*/\1 \2 \3/p' "$f")
    done
    [ $declared -gt 0 ] || die "no *Style(name,Class) declarations found in the copied style headers"
    grep -q 'BondMusenElastic::' "$VERIFY_DIR/nm.out" \
        || die "BondMusenElastic (bond_style musen/elastic) is not in $EXE"
    SMOKE_BOND=musen/elastic
else
    SMOKE_BOND=harmonic
fi

cat > "$VERIFY_DIR/in.smoke" <<EOF
units           si
atom_style      hybrid sphere molecular
atom_modify     map array
newton          off on
communicate     single cutoff 1e-4 vel yes
region          box block -1e-4 1e-4 -1e-4 1e-4 -1e-4 1e-4 units box
create_box      1 box
bond_style      $SMOKE_BOND
print           "LIGGGHTS_BPM_SMOKE_OK"
EOF
smoke_rc=0
( cd "$VERIFY_DIR" && OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 \
    timeout 120 "$EXE" -in in.smoke -log none ) > "$VERIFY_DIR/smoke.out" 2>&1 || smoke_rc=$?
if [ $smoke_rc -ne 0 ] || ! grep -q '^LIGGGHTS_BPM_SMOKE_OK' "$VERIFY_DIR/smoke.out"; then
    tail -n 20 "$VERIFY_DIR/smoke.out" >&2 || true
    die "smoke run with 'bond_style $SMOKE_BOND' failed (exit $smoke_rc): $EXE"
fi
log "verified: the executable runs a deck with 'bond_style $SMOKE_BOND'"

TOTAL_ELAPSED=$((SECONDS - START_SECONDS))
log "build OK: make took ${MAKE_ELAPSED}s, total ${TOTAL_ELAPSED}s (jobs=$JOBS, ccache=$USE_CCACHE)"
log "executable: $EXE"
log "symlink:    $LINK -> $EXE"
echo "LIGGGHTS_BPM_SRC_EXE=$LINK"
