#!/bin/bash
# The Debian package as a cluster node gets it: built from the build folder by CPack, checked by
# lintian (no error), installed on this machine with apt-get (its dependencies by their Debian
# names), the sample ingest and batch run from the installed files alone (installed pipelines,
# BIN unset, no build tree on PATH) with the objects found per photo equal to those of the same
# run from the build tree; then removed, leaving no file of it. On the way, where each kind of
# pipelines finds its tools (BIN=, an installation's prefix, PATH, the source tree's build/).
#   tests/package_test.sh BUILD [CPACK]
# Needs root and dpkg (exit 77, skipped, otherwise). It installs into /usr: one run at a time on
# the machine (a lock), and a package left installed by an earlier run that died is removed first.
set -u
BUILD=$(realpath "$1")
CPACK=${2:-cpack}
SRC=$(realpath "$(dirname "$0")/..")
skip() { echo "package_test: SKIPPED: $*"; exit 77; }
[ "$(id -u)" = 0 ] || skip "not root: installing the package needs root"
command -v dpkg >/dev/null && command -v dpkg-query >/dev/null && command -v dpkg-deb >/dev/null ||
  skip "no dpkg: not a Debian system"
fail() { echo "package_test: FAILED: $*" >&2; exit 1; }
step() { echo "package_test: $(( SECONDS - START )) s: $*"; }
START=$SECONDS
export DEBIAN_FRONTEND=noninteractive

exec 9>/tmp/.defrecon-package-test.lock
flock -w 600 9 || fail "another package test holds /tmp/.defrecon-package-test.lock"

installed() {  # whether dpkg knows defrecon in any state but not-installed
  local s
  s=$(dpkg-query -W -f='${db:Status-Status}' defrecon 2>/dev/null) && [ -n "$s" ] &&
    [ "$s" != not-installed ]
}
# Whatever state an earlier run left it in (half-installed included).
purge() { installed && dpkg --purge --force-remove-reinstreq defrecon >/dev/null; }

T=$(mktemp -d "${TMPDIR:-/tmp}/defrecon-package-XXXXXX")
cleanup() {
  if installed; then echo "package_test: removing the package left installed"; purge; fi
  rm -rf "$T"
}
trap cleanup EXIT
trap 'exit 143' TERM INT HUP
if installed; then
  echo "package_test: defrecon is installed (an earlier run that died?): purging it first"
  purge || fail "could not purge the defrecon package already installed"
fi

# The package, from what the build folder has built.
step "cpack"
"$CPACK" -G DEB --config "$BUILD/CPackConfig.cmake" -B "$T/pkg" >"$T/cpack.log" 2>&1 ||
  fail "cpack: $(tail -20 "$T/cpack.log")"
version=$(sed -n 's/^set(CPACK_PACKAGE_VERSION "\(.*\)")$/\1/p' "$BUILD/CPackConfig.cmake")
deb=$T/pkg/defrecon_${version}_$(dpkg --print-architecture).deb
[ -f "$deb" ] || fail "no $deb: $(ls "$T/pkg")"
echo "package_test: $(basename "$deb"), $(( $(stat -c %s "$deb") / 1024 )) KiB"
dpkg-deb -c "$deb" | awk '{print $6}' | sed 's|^\./|/|' >"$T/contents"
expect="/usr/share/defrecon/pipelines/ingest.mk /usr/share/defrecon/pipelines/reconstruct.mk
  /usr/share/defrecon/pipelines/chunks.mk /usr/share/defrecon/pipelines/bin.mk
  /usr/share/defrecon/schemas/result.schema.json /usr/share/doc/defrecon/copyright
  /usr/share/doc/defrecon/changelog.gz"
for tool in $(ls "$BUILD/bin"); do
  expect="$expect /usr/bin/$tool /usr/share/man/man1/$tool.1.gz"
done
for f in $expect; do grep -qx "$f" "$T/contents" || fail "$f not in the package"; done
depends=$(dpkg-deb -f "$deb" Depends)
echo "package_test: Depends: $depends"
for d in colmap make libc6 libopencv-core406 libsqlite3-0; do
  echo ", $depends," | grep -Eq "[, ]$d[ ,(]" || fail "Depends lacks $d"
done
if command -v lintian >/dev/null; then
  step "lintian"
  lintian --fail-on error "$deb" >"$T/lintian.log" 2>"$T/lintian.err" ||
    fail "lintian: $(cat "$T/lintian.log" "$T/lintian.err")"
  echo "package_test: lintian: no error ($(wc -l <"$T/lintian.log") warning(s) or other tag(s))"
  sed 's/^/  /' "$T/lintian.log"
else
  echo "package_test: lintian not installed: not checked"
fi

step "installing"
if command -v apt-get >/dev/null; then
  apt-get install -y -q -o DPkg::Lock::Timeout=300 --no-install-recommends "$deb" \
    >"$T/install.log" 2>&1 || fail "apt-get install: $(tail -20 "$T/install.log")"
else
  dpkg -i "$deb" >"$T/install.log" 2>&1 || fail "dpkg -i: $(tail -20 "$T/install.log")"
fi
installed || fail "defrecon not installed after the installation"
P=/usr/share/defrecon/pipelines
grep -qx 'DEFRECON_INSTALLED_BIN := /usr/bin' $P/bin.mk || fail "$P/bin.mk: $(cat $P/bin.mk)"

# The sample ingest and batch, from the build tree (the reference) and from the installed
# files alone: a clean environment (no BIN, DEFRECON_*, MAKEFLAGS) whose PATH holds no build
# tree, from a folder outside the sources.
run_build() {
  make --no-print-directory -f "$SRC/pipelines/ingest.mk" OBJECTS="$SRC/sample_data/objects" \
    DB="$T/build/objects.db" BIN="$BUILD/bin" -j2 &&
  make --no-print-directory -f "$SRC/pipelines/reconstruct.mk" IMAGES="$SRC/sample_data/real" \
    DB="$T/build/objects.db" OUT="$T/build/out" BIN="$BUILD/bin" -j2
}
clean_env() { (cd "$T" && env -i HOME="$T" PATH=/usr/sbin:/usr/bin:/sbin:/bin LC_ALL=C.UTF-8 "$@"); }
run_installed() {
  clean_env make --no-print-directory -f $P/ingest.mk OBJECTS="$SRC/sample_data/objects" \
    DB="$T/inst/objects.db" -j2 &&
  clean_env make --no-print-directory -f $P/reconstruct.mk IMAGES="$SRC/sample_data/real" \
    DB="$T/inst/objects.db" OUT="$T/inst/out" -j2
}
step "ingest and batch from the build tree"
run_build >"$T/build.log" 2>&1 || fail "from the build tree: $(tail -20 "$T/build.log")"
step "ingest and batch from the installed package"
run_installed >"$T/inst.log" 2>&1 || fail "from the package: $(tail -20 "$T/inst.log")"
grep -q '^/usr/bin/sfm-template ' "$T/inst.log" || fail "the installed ingest did not run /usr/bin/sfm-template"
grep -F -e "$BUILD/" -e "$SRC/build" "$T/inst.log" && fail "the installed run names a build tree (above)"

# What was found: the objects in the database, and per photo the objects reconstructed.
found() {  # $1: run folder, $2: objectdb
  "$2" -q --db "$1/objects.db" list | awk 'NR > 1 {print "object", $1, $2}' | sort
  python3 - "$1/out/summary.json" <<'EOF'
import json, sys
s = json.load(open(sys.argv[1]))
for p in sorted(s["per_photo"], key=lambda p: p["photo"]):
    print("photo", p["photo"] + ":", " ".join(sorted(p["objects"])) or "-")
for f in s["failed"]:
    print("failed", f["photo"])
EOF
}
found "$T/build" "$BUILD/bin/objectdb" >"$T/build.found" || fail "reading the build tree's results"
found "$T/inst" /usr/bin/objectdb >"$T/inst.found" || fail "reading the package's results"
grep -q '^photo .*: [a-z]' "$T/build.found" || fail "no object found in any photo: $(cat "$T/build.found")"
diff "$T/build.found" "$T/inst.found" >&2 || fail "the package's results differ from the build tree's"
# The batch report, by the installed tool with the installed three.js.
[ -f "$T/inst/out/report/index.html" ] || fail "the installed batch wrote no report: $(tail -5 "$T/inst.log")"
cmp -s /usr/share/defrecon/report/three.min.js "$T/inst/out/report/assets/three.min.js" ||
  fail "the installed report does not hold /usr/share/defrecon/report/three.min.js"
sed 's/^/  /' "$T/inst.found"

# Where the tools are taken from, without running them (make -n prints the recipes).
bin_of() {  # the BIN the reconstruct pipeline $1 uses, given the make arguments after it
  local mk=$1; shift
  (cd "$T" && env -i HOME="$T" PATH="${DRY_PATH:-/usr/sbin:/usr/bin:/sbin:/bin}" \
    make -n --no-print-directory -f "$mk" IMAGES="$SRC/sample_data/real" \
    DB="$T/inst/objects.db" OUT="$T/dry" "$@" 2>&1) |
    grep -o '[^[:space:];]*/recognize ' | head -n 1 | sed 's|/recognize $||'
}
expect_bin() {  # what, expected, got
  [ "$3" = "$2" ] || fail "$1: BIN '$3', expected '$2'"
  echo "package_test: BIN of $1: $3"
}
mkdir -p "$T/elsewhere/bin" "$T/path" && ln -s /usr/bin/sfm-template "$T/path/sfm-template"
expect_bin "the package's pipelines" /usr/bin "$(bin_of $P/reconstruct.mk)"
expect_bin "the package's pipelines with BIN=" "$T/elsewhere/bin" \
  "$(bin_of $P/reconstruct.mk BIN="$T/elsewhere/bin")"
expect_bin "the source pipelines" "$SRC/build/bin" "$(bin_of "$SRC/pipelines/reconstruct.mk")"
expect_bin "the source pipelines with BIN=" "$BUILD/bin" \
  "$(bin_of "$SRC/pipelines/reconstruct.mk" BIN="$BUILD/bin")"
cmake --install "$BUILD" --prefix "$T/opt" >"$T/opt.log" 2>&1 || fail "cmake --install: $(tail "$T/opt.log")"
expect_bin "pipelines installed into a prefix" "$T/opt/bin" \
  "$(bin_of "$T/opt/share/defrecon/pipelines/reconstruct.mk")"
rm -r "$T/opt/bin"  # the tools moved away from their prefix: those on PATH
expect_bin "pipelines whose prefix lost its tools" "$T/path" \
  "$(DRY_PATH="$T/path:/usr/bin:/bin" bin_of "$T/opt/share/defrecon/pipelines/reconstruct.mk")"
mkdir "$T/empty"
(cd "$T" && env -i PATH="$T/empty" "$(command -v make)" -n -f "$T/opt/share/defrecon/pipelines/reconstruct.mk" \
  IMAGES=x DB=x OUT=x) >"$T/none.log" 2>&1 && fail "pipelines without their tools, none on PATH: no error"
grep -q "neither in $T/opt/bin nor on PATH" "$T/none.log" || fail "no tools: $(cat "$T/none.log")"

# Removed cleanly: nothing of the package left.
step "removing"
dpkg-query -L defrecon >"$T/files" || fail "dpkg-query -L defrecon"
if command -v apt-get >/dev/null; then
  apt-get remove -y -q -o DPkg::Lock::Timeout=300 defrecon >"$T/remove.log" 2>&1 ||
    fail "apt-get remove: $(tail -20 "$T/remove.log")"
else
  dpkg -r defrecon >"$T/remove.log" 2>&1 || fail "dpkg -r: $(tail -20 "$T/remove.log")"
fi
installed && fail "still known to dpkg after the removal: $(dpkg-query -W -f='${db:Status-Status}' defrecon)"
left=$(while IFS= read -r f; do
  if [ -L "$f" ] || [ -f "$f" ]; then echo "$f"; fi
done <"$T/files")
for d in /usr/share/defrecon /usr/share/doc/defrecon; do [ -e "$d" ] && left="$left $d"; done
[ -z "$left" ] || fail "left after the removal: $left"
step "done: package built, lintian clean, installed, same objects found per photo as the build tree ($(grep -c '^photo' "$T/inst.found") photos), removed without leftovers"
