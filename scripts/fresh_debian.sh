#!/usr/bin/env bash
# Run README's two commands, `make demo` and `make test`, on a fresh Debian root.
#
# usage: sudo bash scripts/fresh_debian.sh bookworm|trixie [options]
#   --no-recommends   write APT::Install-Recommends "false" into the root first (as a Dockerfile does)
#   --tree            test the working tree (uncommitted changes too); default: the checkout's HEAD commit,
#                     which is what a user who clones gets
#   --user            run the two commands as an unprivileged user with sudo (default: as root)
#   --repo PATH       the git checkout to test (default: the one holding this script)
#   --logs DIR        where the logs go (default: ./fresh-RELEASE-TIMESTAMP)
#   --apt-cache DIR   keep downloaded .deb files in DIR between runs (the root itself stays fresh)
#   --mirror URL      Debian mirror (default http://deb.debian.org/debian)
#   --keep            keep the root afterwards (its mounts are removed all the same)
#   --reference-urdf FILE   copy FILE into the root and pass CW1_REFERENCE_URDF (the tests against
#                     an independent youBot URDF skip without it)
#
# A maintainer tool, not part of CI: it needs root (debootstrap, mount, unshare) and downloads about
# a gigabyte. It makes a minbase root with debootstrap, binds it onto itself (a mount point, as
# pivot_root and bubblewrap need), mounts /proc, /sys, /dev, /dev/pts and a
# tmpfs on /dev/shm, clones the package into it, installs make, git and ca-certificates (and sudo
# with --user), and runs each command, entered by pivot_root in a mount namespace of its own (a
# chrooted process may not make user namespaces, which the cohort grader's sandbox needs), under `env -i HOME=... PATH=/usr/local/bin:/usr/bin:/bin`,
# printing both results at the end. If the host reaches PyPI through a TLS proxy that only it trusts,
# the files named by its PIP_CERT / REQUESTS_CA_BUNDLE are copied into the root and the variables
# passed on (as are PIP_INDEX_URL, PIP_EXTRA_INDEX_URL, PIP_TRUSTED_HOST and the proxy variables).
# The mounts are always removed, also on an error or Ctrl-C; the root is deleted only once nothing is
# mounted below it.
set -euo pipefail
{ # bash parses the whole block before running it: editing this file during a run is harmless

usage() { sed -n '4,16p' "$0" | sed 's/^# \{0,1\}//' >&2; exit 2; }

release="" recommends=1 tree=0 as_user=0 keep=0 repo="" logs="" apt_cache="" reference=""
mirror=http://deb.debian.org/debian
while [ $# -gt 0 ]; do
  case $1 in
    bookworm|trixie) release=$1 ;;
    --no-recommends) recommends=0 ;;
    --tree) tree=1 ;;
    --user) as_user=1 ;;
    --keep) keep=1 ;;
    --repo) repo=$2; shift ;;
    --logs) logs=$2; shift ;;
    --apt-cache) apt_cache=$2; shift ;;
    --mirror) mirror=$2; shift ;;
    --reference-urdf) reference=$(cd "$(dirname "$2")" && pwd)/$(basename "$2"); shift ;;
    *) usage ;;
  esac
  shift
done
[ -n "$release" ] || usage
[ "$(id -u)" = 0 ] || { echo "fresh_debian.sh: needs root (debootstrap, mount, unshare)" >&2; exit 2; }
command -v debootstrap >/dev/null || { echo "fresh_debian.sh: apt-get install debootstrap" >&2; exit 2; }
repo=$(cd "${repo:-$(dirname "$0")/..}" && git rev-parse --show-toplevel)
stamp=$(date -u +%Y%m%dT%H%M%SZ)
logs=$(mkdir -p "${logs:-fresh-$release-$stamp}" && cd "${logs:-fresh-$release-$stamp}" && pwd)
root=$(mktemp -d "${TMPDIR:-/var/tmp}/cw1-fresh-$release-XXXXXX")
chmod 755 "$root"     # the root's /: mktemp makes it 0700, which locks out _apt and --user
log() { printf '[%s] %s\n' "$(date -u +%H:%M:%S)" "$*" | tee -a "$logs/summary.txt"; }

mounted() { awk -v r="$root" '$2 == r || index($2, r "/") == 1 { print $2 }' /proc/self/mounts | sort -r; }
cleanup() {
  local rc=$? pid link
  trap - EXIT INT TERM
  # Processes left inside the root (a daemon a test started) would keep its mounts busy.
  for pid in $(ls /proc | grep -E '^[0-9]+$'); do
    link=$(readlink "/proc/$pid/root" 2>/dev/null) || continue
    case $link in "$root"|"$root"/*) kill -KILL "$pid" 2>/dev/null || true ;; esac
  done
  for m in $(mounted); do umount "$m" 2>/dev/null || umount -l "$m" || true; done
  if [ -n "$(mounted)" ]; then
    echo "fresh_debian.sh: still mounted below $root, not deleting it:" >&2; mounted >&2
  elif [ "$keep" = 1 ]; then
    echo "fresh_debian.sh: root kept in $root" >&2
  else
    rm -rf --one-file-system "$root"
  fi
  exit "$rc"
}
trap cleanup EXIT
trap 'exit 130' INT TERM

log "release=$release recommends=$([ $recommends = 1 ] && echo on || echo off) user=$([ $as_user = 1 ] && echo yes || echo root) source=$([ $tree = 1 ] && echo working-tree || echo HEAD) $(git -C "$repo" rev-parse --short HEAD)"
log "root $root, logs $logs"

t0=$(date +%s)
cache_opt=()
if [ -n "$apt_cache" ]; then mkdir -p "$apt_cache"; cache_opt=(--cache-dir="$(cd "$apt_cache" && pwd)"); fi
debootstrap --variant=minbase "${cache_opt[@]}" "$release" "$root" "$mirror" > "$logs/debootstrap.log" 2>&1 \
  || { tail -n 20 "$logs/debootstrap.log"; log "debootstrap failed"; exit 1; }
log "debootstrap: $(( $(date +%s) - t0 )) s"

# The root a mount point of its own, as pivot_root (below) and bubblewrap need.
mount --bind "$root" "$root"
mount -t proc proc "$root/proc"
mount -t sysfs sysfs "$root/sys"
mount --bind /dev "$root/dev"
mount --bind /dev/pts "$root/dev/pts"
mount -t tmpfs -o mode=1777 shm "$root/dev/shm"
if [ -n "$apt_cache" ]; then mount --bind "$(cd "$apt_cache" && pwd)" "$root/var/cache/apt/archives"; fi
cp -L /etc/resolv.conf "$root/etc/resolv.conf"
grep -qw localhost "$root/etc/hosts" 2>/dev/null || printf '127.0.0.1\tlocalhost\n::1\tlocalhost\n' >> "$root/etc/hosts"
grep -qw "$(hostname)" "$root/etc/hosts" || printf '127.0.1.1\t%s\n' "$(hostname)" >> "$root/etc/hosts"
if [ "$recommends" = 0 ]; then
  echo 'APT::Install-Recommends "false";' > "$root/etc/apt/apt.conf.d/90no-recommends"
fi

# The environment of the commands: HOME and PATH, plus how this host reaches PyPI.
home=/root
[ "$as_user" = 1 ] && home=/home/user
envs=(HOME=$home PATH=/usr/local/bin:/usr/bin:/bin)
for var in PIP_CERT REQUESTS_CA_BUNDLE; do
  file=${!var:-}
  if [ -n "$file" ] && [ -f "$file" ]; then
    mkdir -p "$root/etc/host-ca"
    cp -L "$file" "$root/etc/host-ca/$var.pem"
    envs+=("$var=/etc/host-ca/$var.pem")
  fi
done
if [ -n "$reference" ]; then
  mkdir -p "$root/opt/reference"
  cp -L "$reference" "$root/opt/reference/"
  envs+=("CW1_REFERENCE_URDF=/opt/reference/$(basename "$reference")")
fi
for var in PIP_INDEX_URL PIP_EXTRA_INDEX_URL PIP_TRUSTED_HOST PIP_DEFAULT_TIMEOUT \
           http_proxy https_proxy no_proxy HTTP_PROXY HTTPS_PROXY NO_PROXY; do
  [ -n "${!var:-}" ] && envs+=("$var=${!var}")
done
# Into the root by pivot_root in a mount namespace of its own, not chroot: the kernel refuses user
# namespaces to a chrooted process, and the cohort grader's sandbox (bubblewrap as nobody) needs
# them, as on a real machine. The host's tree, the old root at /.host, is unmounted at once.
mkdir -p "$root/.host"
in_root() {
  unshare --mount --propagation private /bin/sh -c \
    'cd "$0" && pivot_root . .host && cd / && umount -l /.host && exec /usr/bin/env -i "$@"' \
    "$root" "${envs[@]}" "$@"
}

t0=$(date +%s)
base_pkgs="make git ca-certificates"
[ "$as_user" = 1 ] && base_pkgs="$base_pkgs sudo"
in_root /bin/sh -c "apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq $base_pkgs" \
  > "$logs/base.log" 2>&1 || { tail -n 20 "$logs/base.log"; log "installing $base_pkgs failed"; exit 1; }
log "base packages ($base_pkgs): $(( $(date +%s) - t0 )) s"

# The package: a clone of HEAD, or with --tree the working tree laid over it.
dest=$home/cw1
mkdir -p "$root$home"
git clone -q "$repo" "$root$dest"
if [ "$tree" = 1 ]; then
  (cd "$repo" && git ls-files -z --cached --others --exclude-standard \
     | xargs -0 -r sh -c 'for f; do [ -e "$f" ] && printf "%s\0" "$f"; done' sh \
     | tar --null -T - -cf -) | tar -xf - -C "$root$dest"
  (cd "$repo" && git ls-files -z --deleted) | (cd "$root$dest" && xargs -0 -r rm -f --)
fi
if [ "$as_user" = 1 ]; then
  in_root /usr/sbin/useradd --home-dir "$home" --shell /bin/bash user
  echo 'user ALL=(ALL) NOPASSWD: ALL' > "$root/etc/sudoers.d/user"
  chmod 0440 "$root/etc/sudoers.d/user"
  in_root /bin/chown -R user:user "$home"
  run_cmd() { in_root /usr/bin/setpriv --reuid=user --regid=user --init-groups /bin/sh -c "cd $dest && $1"; }
else
  run_cmd() { in_root /bin/sh -c "cd $dest && $1"; }
fi

results=() failed=0
for cmd in "make demo" "make test"; do
  name=${cmd// /_}
  t0=$(date +%s)
  log "$cmd: started"
  set +e
  run_cmd "$cmd" > "$logs/$name.log" 2>&1
  rc=$?
  set -e
  secs=$(( $(date +%s) - t0 ))
  results+=("$cmd: exit $rc after $secs s")
  [ "$rc" = 0 ] || failed=1
  if [ "$cmd" = "make demo" ] && [ -d "$root$dest/demo" ]; then
    mkdir -p "$logs/demo" && cp "$root$dest"/demo/*.png "$logs/demo/" 2>/dev/null || true
  fi
  log "$cmd: exit $rc after $secs s"
done
# The details behind the summaries: catkin's logs and the JUnit results of every rostest.
ws=$root$dest/build/catkin_ws
for f in build.log rostest.log; do if [ -f "$ws/$f" ]; then cp "$ws/$f" "$logs/catkin_$f"; fi; done
if [ -d "$ws/build/test_results" ]; then cp -r "$ws/build/test_results" "$logs/test_results"; fi

{
  echo "== $release, recommends $([ $recommends = 1 ] && echo on || echo off), as $([ $as_user = 1 ] && echo 'user (sudo)' || echo root)"
  printf '%s\n' "${results[@]}"
  echo "-- make demo, last lines:"; tail -n 12 "$logs/make_demo.log"
  echo "-- make test, summaries:"
  grep -E '^=+ .*(passed|failed|error).* in [0-9.]+s|^FAILED |^ERROR |^rostest: |^    failed: ' "$logs/make_test.log" || tail -n 30 "$logs/make_test.log"
} | tee -a "$logs/summary.txt"
exit "$failed"
}
