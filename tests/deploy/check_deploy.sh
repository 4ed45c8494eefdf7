#!/usr/bin/env bash
# Offline checks of the deployment files. check_deploy.sh systemd|k8s AFFORDD_BINARY
# Exit 77 (CTest: skipped) when the tool a check needs is not on this machine.
set -euo pipefail
cd "$(dirname "$0")/../.."
what="$1"
affordd="$2"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT

case "$what" in
  systemd)
    command -v systemd-analyze >/dev/null || { echo "no systemd-analyze here"; exit 77; }
    # The unit names the installed binary; verify it against the one just built.
    sed "s|/usr/local/bin/affordd|$affordd|" deploy/affordd.service >"$work/affordd.service"
    systemd-analyze verify "$work/affordd.service" 2>"$work/verify.txt" || true
    if [ -s "$work/verify.txt" ]; then
      cat "$work/verify.txt" >&2
      exit 1
    fi
    echo "deploy/affordd.service verifies"
    ;;
  k8s)
    command -v yamllint >/dev/null || { echo "no yamllint here (deploy/install-deps.sh)"; exit 77; }
    yamllint -s -c deploy/k8s/.yamllint deploy/k8s
    command -v kubectl >/dev/null || { echo "no kubectl here: only yamllint ran"; exit 77; }
    # Rendered offline; `kubectl apply --dry-run=client` needs an API server to ask for its
    # schemas, which a CI machine does not have.
    kubectl kustomize deploy/k8s >"$work/fleet.yaml"
    /usr/bin/python3 tests/deploy/check_k8s.py "$work/fleet.yaml" "$affordd"
    ;;
  *)
    echo "usage: check_deploy.sh systemd|k8s AFFORDD" >&2
    exit 2
    ;;
esac
