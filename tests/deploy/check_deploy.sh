#!/usr/bin/env bash
# Offline checks of the deployment files. check_deploy.sh systemd|k8s AFFORDD_BINARY [NPM_DIR]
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
    # Rendered offline, then checked against the API's schemas: `kubectl apply --dry-run=client`
    # would fetch them from an API server, which a CI machine does not have; npm's
    # kubernetes-models carries the same OpenAPI schemas.
    kubectl kustomize deploy/k8s >"$work/fleet.yaml"
    /usr/bin/python3 tests/deploy/check_k8s.py "$work/fleet.yaml" "$affordd"
    command -v node >/dev/null && command -v npm >/dev/null ||
      { echo "no node/npm here: the schemas were not checked"; exit 77; }
    npm_dir="${3:?the folder for npm packages}"
    if [ ! -f "$npm_dir/node_modules/kubernetes-models/package.json" ]; then
      npm install --prefix "$npm_dir" --no-audit --no-fund --silent \
        kubernetes-models@5.1.0 js-yaml@4.1.0 >/dev/null
    fi
    node tests/deploy/validate_k8s.mjs "$npm_dir/node_modules" "$work/fleet.yaml"
    ;;
  *)
    echo "usage: check_deploy.sh systemd|k8s AFFORDD [NPM_DIR]" >&2
    exit 2
    ;;
esac
