#!/usr/bin/env python3
"""The Kubernetes workloads in deploy/ checked as a cluster would admit them.

1. The "restricted" Pod Security Standard, every control of its latest
   version (baseline's included), as Kubernetes' Pod Security Admission
   evaluates a pod template: the controls and their allowed values follow
   the admission plug-in's checks (kubernetes/pod-security-admission,
   policy/check_*.go), a Go library this machine cannot build (its modules
   are not reachable), written out here control by control.
2. What a shared cluster asks of a batch Job beyond that: CPU and memory
   limits on every container, a deadline (activeDeadlineSeconds), a TTL
   after it finishes, and an image named by a fixed tag (never `latest`,
   never untagged), the one given with --image when given.

    k8s_policy.py [--image affcore:0.1.0] FILE.yaml...

Prints one line for each workload and each violation (file, workload,
control, detail) and exits 1 if there is any.
"""

import argparse
import sys

import yaml

# Pod Security Standards, restricted (latest).
ALLOWED_VOLUMES = {
    "configMap", "csi", "downwardAPI", "emptyDir", "ephemeral", "image",
    "persistentVolumeClaim", "projected", "secret",
}
ALLOWED_SYSCTLS = {
    "kernel.shm_rmid_forced", "net.ipv4.ip_local_port_range",
    "net.ipv4.tcp_syncookies", "net.ipv4.ping_group_range",
    "net.ipv4.ip_unprivileged_port_start", "net.ipv4.ip_local_reserved_ports",
    "net.ipv4.tcp_keepalive_time", "net.ipv4.tcp_fin_timeout",
    "net.ipv4.tcp_keepalive_intvl", "net.ipv4.tcp_keepalive_probes",
    "net.ipv4.tcp_rmem", "net.ipv4.tcp_wmem",
    "net.ipv4.tcp_slow_start_after_idle", "net.ipv4.tcp_notsent_lowat",
}
SELINUX_TYPES = {"", "container_t", "container_init_t", "container_kvm_t", "container_engine_t"}
PROFILE_TYPES = {"RuntimeDefault", "Localhost"}
APPARMOR_ANNOTATION = "container.apparmor.security.beta.kubernetes.io/"


def containers(spec):
    for key in ("initContainers", "containers", "ephemeralContainers"):
        for c in spec.get(key) or []:
            yield c


def ctx(c):
    return c.get("securityContext") or {}


def restricted(meta, spec):
    """Each violated control as (control, detail)."""
    out = []
    pod = spec.get("securityContext") or {}
    cs = list(containers(spec))
    user_namespace = spec.get("hostUsers") is False

    # Baseline.
    if (pod.get("windowsOptions") or {}).get("hostProcess") or any(
        (ctx(c).get("windowsOptions") or {}).get("hostProcess") for c in cs
    ):
        out.append(("hostProcess", "windowsOptions.hostProcess must not be true"))
    for key in ("hostNetwork", "hostPID", "hostIPC"):
        if spec.get(key):
            out.append(("hostNamespaces", f"{key} must not be true"))
    for c in cs:
        if ctx(c).get("privileged"):
            out.append(("privileged", f"container {c.get('name')!r} must not set privileged=true"))
        for port in c.get("ports") or []:
            if port.get("hostPort"):
                out.append(("hostPorts", f"container {c.get('name')!r} must not set hostPort"))
        handlers = [c.get(p) for p in ("livenessProbe", "readinessProbe", "startupProbe")]
        handlers += [(c.get("lifecycle") or {}).get(h) for h in ("postStart", "preStop")]
        for h in filter(None, handlers):
            for kind in ("httpGet", "tcpSocket"):
                if (h.get(kind) or {}).get("host"):
                    out.append(("hostProbesAndHostLifecycle",
                                f"container {c.get('name')!r} must not set {kind}.host"))
        if ctx(c).get("procMount", "Default") != "Default":
            out.append(("procMount", f"container {c.get('name')!r} must not set procMount"))
    for who, sc in [("pod", pod)] + [(f"container {c.get('name')!r}", ctx(c)) for c in cs]:
        apparmor = sc.get("appArmorProfile")
        if apparmor is not None and apparmor.get("type") not in PROFILE_TYPES:
            out.append(("appArmorProfile", f"{who} must not set appArmorProfile.type {apparmor.get('type')!r}"))
        selinux = sc.get("seLinuxOptions")
        if selinux is not None and (
            selinux.get("type", "") not in SELINUX_TYPES or selinux.get("user") or selinux.get("role")
        ):
            out.append(("seLinuxOptions", f"{who} must not set seLinuxOptions {selinux!r}"))
    for key, value in ((meta or {}).get("annotations") or {}).items():
        if key.startswith(APPARMOR_ANNOTATION) and not (
            value in ("", "runtime/default") or value.startswith("localhost/")
        ):
            out.append(("appArmorProfile", f"annotation {key} must not be {value!r}"))
    for sysctl in pod.get("sysctls") or []:
        if sysctl.get("name") not in ALLOWED_SYSCTLS:
            out.append(("sysctls", f"sysctl {sysctl.get('name')!r} is not allowed"))

    # Restricted.
    for v in spec.get("volumes") or []:
        kinds = set(v) - {"name"}
        if not kinds & ALLOWED_VOLUMES:
            out.append(("restrictedVolumes", f"volume {v.get('name')!r} has type {sorted(kinds)}"))
    windows = (spec.get("os") or {}).get("name") == "windows"
    for c in cs:
        if not windows and ctx(c).get("allowPrivilegeEscalation") is not False:
            out.append(("allowPrivilegeEscalation",
                        f"container {c.get('name')!r} must set securityContext.allowPrivilegeEscalation=false"))
        caps = ctx(c).get("capabilities") or {}
        if "ALL" not in (caps.get("drop") or []):
            out.append(("capabilities_restricted",
                        f"container {c.get('name')!r} must set securityContext.capabilities.drop=[\"ALL\"]"))
        added = [a for a in caps.get("add") or [] if a != "NET_BIND_SERVICE"]
        if added:
            out.append(("capabilities_restricted", f"container {c.get('name')!r} must not add {added}"))
    if not user_namespace:
        pod_non_root = pod.get("runAsNonRoot")
        if pod_non_root is False:
            out.append(("runAsNonRoot", "pod must not set securityContext.runAsNonRoot=false"))
        for c in cs:
            mine = ctx(c).get("runAsNonRoot")
            if mine is False or (mine is None and pod_non_root is not True):
                out.append(("runAsNonRoot",
                            f"pod or container {c.get('name')!r} must set securityContext.runAsNonRoot=true"))
        for who, sc in [("pod", pod)] + [(f"container {c.get('name')!r}", ctx(c)) for c in cs]:
            if sc.get("runAsUser") == 0:
                out.append(("runAsUser", f"{who} must not set runAsUser=0"))
    pod_seccomp = (pod.get("seccompProfile") or {}).get("type")
    if pod_seccomp is not None and pod_seccomp not in PROFILE_TYPES:
        out.append(("seccompProfile", f"pod must not set seccompProfile.type {pod_seccomp!r}"))
    for c in cs:
        mine = (ctx(c).get("seccompProfile") or {}).get("type")
        if mine is not None and mine not in PROFILE_TYPES:
            out.append(("seccompProfile", f"container {c.get('name')!r} must not set seccompProfile.type {mine!r}"))
        elif mine is None and pod_seccomp not in PROFILE_TYPES:
            out.append(("seccompProfile",
                        f"pod or container {c.get('name')!r} must set seccompProfile.type RuntimeDefault or Localhost"))
    return out


def batch_rules(doc, spec, image):
    out = []
    job = doc.get("spec") or {}
    if doc.get("kind") == "Job":
        if not isinstance(job.get("activeDeadlineSeconds"), int):
            out.append(("deadline", "spec.activeDeadlineSeconds must be set"))
        if not isinstance(job.get("ttlSecondsAfterFinished"), int):
            out.append(("ttl", "spec.ttlSecondsAfterFinished must be set"))
    for c in containers(spec):
        limits = (c.get("resources") or {}).get("limits") or {}
        for resource in ("cpu", "memory"):
            if resource not in limits:
                out.append(("limits", f"container {c.get('name')!r} must set resources.limits.{resource}"))
        name = c.get("image", "")
        tag = name.rsplit("/", 1)[-1].partition(":")[2]
        if "@" not in name and (not tag or tag == "latest"):
            out.append(("image", f"container {c.get('name')!r} image {name!r} must have a fixed tag"))
        elif image and name != image:
            out.append(("image", f"container {c.get('name')!r} image {name!r} is not {image!r}"))
    return out


def pod_parts(doc):
    kind = doc.get("kind")
    spec = doc.get("spec") or {}
    if kind == "Pod":
        return doc.get("metadata"), spec
    if kind == "CronJob":
        spec = (spec.get("jobTemplate") or {}).get("spec") or {}
    template = spec.get("template")
    if template is None:
        return None, None
    return template.get("metadata"), template.get("spec") or {}


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--image", help="the image every container must name")
    parser.add_argument("files", nargs="+")
    args = parser.parse_args()
    bad = 0
    for path in args.files:
        try:
            with open(path, encoding="utf-8") as f:
                docs = [d for d in yaml.safe_load_all(f) if d]
        except (OSError, yaml.YAMLError) as e:
            print(f"{path}: cannot be read: {e}")
            bad += 1
            continue
        for doc in docs:
            name = f"{doc.get('kind')}/{(doc.get('metadata') or {}).get('name')}"
            meta, spec = pod_parts(doc)
            if spec is None:
                print(f"{path}: {name}: not a workload, skipped")
                continue
            problems = restricted(meta, spec) + batch_rules(doc, spec, args.image)
            for control, detail in problems:
                print(f"{path}: {name}: {control}: {detail}")
            if not problems:
                print(f"{path}: {name}: passes the restricted Pod Security Standard, with limits, deadline, TTL and a fixed image")
            bad += len(problems)
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
