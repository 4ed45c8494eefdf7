"""Offline checks of deploy/k8s: that the manifests hang together (selectors, ports, probes, the
autoscaler's target, the replicas' writer) and that every affordd flag they pass exists.
Usage: check_k8s.py MANIFESTS.yaml AFFORDD   (MANIFESTS: the output of kubectl kustomize)"""

import re
import subprocess
import sys

import yaml


def fail(message: str) -> None:
    print(f"check_k8s: {message}", file=sys.stderr)
    sys.exit(1)


def main() -> None:
    with open(sys.argv[1]) as f:
        documents = [d for d in yaml.safe_load_all(f) if d]
    usage = subprocess.run([sys.argv[2], "--help"], capture_output=True, text=True).stdout
    flags = set(re.findall(r"--[a-z][a-z-]+", usage))
    by_kind = {}
    for d in documents:
        by_kind.setdefault(d["kind"], {})[d["metadata"]["name"]] = d
    workloads = {**by_kind.get("Deployment", {}), **by_kind.get("StatefulSet", {})}
    if set(workloads) != {"affordd-writer", "affordd-replica"}:
        fail(f"expected the writer StatefulSet and the replica Deployment, got {sorted(workloads)}")
    if "affordd-writer" not in by_kind.get("StatefulSet", {}):
        fail("the writer must be a StatefulSet (its database is on a volume)")
    for name, w in workloads.items():
        spec = w["spec"]
        labels = spec["template"]["metadata"]["labels"]
        for key, value in spec["selector"]["matchLabels"].items():
            if labels.get(key) != value:
                fail(f"{name}: selector {key}={value} does not select its own pods")
        container = spec["template"]["spec"]["containers"][0]
        ports = {p["name"]: p["containerPort"] for p in container["ports"]}
        if container["readinessProbe"].get("grpc", {}).get("port") != ports.get("grpc"):
            fail(f"{name}: the readiness probe must be gRPC health on the grpc port")
        if "livenessProbe" not in container:
            fail(f"{name}: no liveness probe")
        if not spec["template"]["spec"]["securityContext"].get("runAsNonRoot"):
            fail(f"{name}: must run as non-root")
        for arg in container["args"]:
            flag = arg.split("=")[0]
            if flag not in flags:
                fail(f"{name}: affordd has no flag {flag}")
        w["ports"] = ports
    for name, service in by_kind.get("Service", {}).items():
        selected = [w for w in workloads.values() if all(
            w["spec"]["template"]["metadata"]["labels"].get(k) == v
            for k, v in service["spec"]["selector"].items())]
        if len(selected) != 1:
            fail(f"Service {name} selects {len(selected)} workloads")
        for port in service["spec"]["ports"]:
            if port["targetPort"] not in selected[0]["ports"]:
                fail(f"Service {name}: target port {port['targetPort']} is not a container port")
    if by_kind["Service"]["affordd-replicas"]["spec"].get("clusterIP") != "None":
        fail("the replicas' Service must be headless (clusterIP: None) for client-side balancing")
    replica_args = workloads["affordd-replica"]["spec"]["template"]["spec"]["containers"][0]["args"]
    writer_port = workloads["affordd-writer"]["ports"]["grpc"]
    if f"--replica-of=affordd-writer:{writer_port}" not in replica_args:
        fail("the replicas must follow the writer's Service (--replica-of=affordd-writer:PORT)")
    for name, hpa in by_kind.get("HorizontalPodAutoscaler", {}).items():
        target = hpa["spec"]["scaleTargetRef"]
        if target["kind"] != "Deployment" or target["name"] not in by_kind["Deployment"]:
            fail(f"autoscaler {name} scales {target['kind']}/{target['name']}, not a Deployment here")
        if hpa["spec"]["metrics"][0]["resource"]["name"] != "cpu":
            fail(f"autoscaler {name} should scale on CPU")
    print(f"check_k8s: {len(documents)} resources hang together")


if __name__ == "__main__":
    main()
