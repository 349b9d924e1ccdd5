#!/usr/bin/env python3
"""Offline check of deploy/k8s against the server and the image (docs/deploy.md).

Two layouts are checked: the base deploy/k8s (the SQLite single-node layout, the embedded default) and the
overlay deploy/k8s/overlays/postgres (a PostgreSQL model store: no volume, no affinity, the URI and password
from a Secret), rendered here by a small kustomize (resources, strategic-merge patches with $patch: delete and
null), together with the PostgreSQL StatefulSet of deploy/k8s/postgres that the overlay's example Secret
points at.

Parses every manifest and checks the fields that must agree with discern-server and deploy/Containerfile:
the server's defaults come from the binary itself (`discern-server --helpfull`), the image's configuration
from the Containerfile's runtime stage (ENV FLAGS_*, EXPOSE, VOLUME, USER, ENTRYPOINT, HEALTHCHECK), the
image name from deploy/image.env (which scripts/container_test.sh builds). The pod's effective server
configuration is: server default < image ENV < Deployment env.

  k8s_check.py --root REPO --server build/bin/discern-server            # the check; exit 1 on any problem
  k8s_check.py --root REPO --server build/bin/discern-server --self-test  # every check catches its mistake

Needs python3 and PyYAML (Debian python3-yaml).
"""

import argparse
import copy
import json
import pathlib
import re
import shlex
import subprocess
import sys

import yaml

EXPECTED_KINDS = {
    "Deployment": "apps/v1",
    "Service": "v1",
    "HorizontalPodAutoscaler": "autoscaling/v2",
    "PersistentVolumeClaim": "v1",
}


def server_defaults(server_binary):
    """Flag name -> default value (as text, quotes removed), from the binary's --helpfull."""
    out = subprocess.run([server_binary, "--helpfull"], capture_output=True, text=True, timeout=30)
    text = " ".join((out.stdout + out.stderr).split())  # undo the help text's line wrapping
    defaults = {}
    for m in re.finditer(r"--(\w+) \(.*?\); default: (\"[^\"]*\"|[^;]*);", text):
        defaults[m.group(1)] = m.group(2).strip('"')
    return defaults


def parse_containerfile(path):
    """The runtime (last) stage of a Dockerfile-syntax file: env, exposed ports, volumes, user, entrypoint."""
    lines, current = [], ""
    for raw in pathlib.Path(path).read_text().splitlines():
        if not current and raw.lstrip().startswith("#"):
            continue
        if raw.rstrip().endswith("\\"):
            current += raw.rstrip()[:-1] + " "
            continue
        current += raw
        if current.strip():
            lines.append(current.strip())
        current = ""
    stages, stage = [], None
    for line in lines:
        word, _, rest = line.partition(" ")
        word = word.upper()
        if word == "FROM":
            stage = {"env": {}, "expose": [], "volume": [], "user": None, "entrypoint": None,
                     "healthcheck": None, "from": rest.strip()}
            stages.append(stage)
        elif stage is None:
            continue
        elif word == "ENV":
            for token in shlex.split(rest):
                key, _, value = token.partition("=")
                stage["env"][key] = value
        elif word == "EXPOSE":
            stage["expose"] += [int(p.split("/")[0]) for p in rest.split()]
        elif word == "VOLUME":
            rest = rest.strip()
            stage["volume"] += json.loads(rest) if rest.startswith("[") else rest.split()
        elif word == "USER":
            stage["user"] = rest.strip()
        elif word == "ENTRYPOINT":
            stage["entrypoint"] = json.loads(rest)
        elif word == "HEALTHCHECK":
            stage["healthcheck"] = rest.strip()
    if not stages:
        raise ValueError(f"{path}: no FROM")
    return stages[-1]


def load_manifests(k8s_dir):
    docs, problems = {}, []
    files = sorted(pathlib.Path(k8s_dir).glob("*.yaml"))
    if not files:
        problems.append(f"{k8s_dir}: no *.yaml manifests")
    for f in files:
        try:
            loaded = [d for d in yaml.safe_load_all(f.read_text()) if d is not None]
        except yaml.YAMLError as e:
            problems.append(f"{f.name}: does not parse: {e}")
            continue
        for d in loaded:
            if not isinstance(d, dict) or "kind" not in d or "apiVersion" not in d:
                problems.append(f"{f.name}: a document without kind/apiVersion")
                continue
            docs.setdefault(d["kind"], []).append((f.name, d))
    return docs, problems


# The strategic-merge keys of the lists the patches touch.
MERGE_KEYS = {"containers": "name", "initContainers": "name", "env": "name", "volumes": "name",
              "volumeMounts": "mountPath", "ports": "containerPort"}


def strip_directives(value):
    if isinstance(value, dict):
        return {k: strip_directives(v) for k, v in value.items() if not k.startswith("$")}
    if isinstance(value, list):
        return [strip_directives(v) for v in value]
    return value


def merge(base, patch):
    """Strategic merge of `patch` into `base` (in place): maps merge, null deletes a key, the lists in
    MERGE_KEYS merge by their key ($patch: delete removes an item), other lists are replaced."""
    for key, value in patch.items():
        if key.startswith("$"):
            continue
        if value is None:
            base.pop(key, None)
        elif isinstance(value, dict) and isinstance(base.get(key), dict):
            merge(base[key], value)
        elif isinstance(value, list) and isinstance(base.get(key), list) and key in MERGE_KEYS:
            merge_key = MERGE_KEYS[key]
            for item in value:
                found = [b for b in base[key] if isinstance(b, dict) and b.get(merge_key) == item.get(merge_key)]
                if item.get("$patch") == "delete":
                    base[key] = [b for b in base[key] if not (isinstance(b, dict) and b in found)]
                elif found:
                    merge(found[0], item)
                else:
                    base[key].append(strip_directives(item))
        else:
            base[key] = strip_directives(copy.deepcopy(value))


def render_kustomization(directory):
    """The documents `kustomize build directory` gives, for the features these manifests use: resources
    (files and directories), patches / patchesStrategicMerge as strategic-merge patches. Raises ValueError."""
    directory = pathlib.Path(directory)
    k = yaml.safe_load((directory / "kustomization.yaml").read_text())
    docs = []
    for resource in k.get("resources", []):
        path = (directory / resource).resolve()
        if path.is_dir():
            docs += render_kustomization(path)
        else:
            docs += [(path.name, d) for d in yaml.safe_load_all(path.read_text()) if d is not None]
    patches = [p["path"] if isinstance(p, dict) else p for p in k.get("patches", []) + k.get("patchesStrategicMerge", [])]
    for patch_file in patches:
        for patch in yaml.safe_load_all((directory / patch_file).read_text()):
            if patch is None:
                continue
            name = patch.get("metadata", {}).get("name")
            targets = [(f, d) for f, d in docs if d.get("kind") == patch.get("kind")
                       and d.get("metadata", {}).get("name") == name]
            if not targets:
                raise ValueError(f"{directory.name}/{patch_file}: patches {patch.get('kind')} {name}, which the "
                                 f"resources do not have")
            if patch.get("$patch") == "delete":
                docs = [(f, d) for f, d in docs if all(d is not t for _, t in targets)]
            else:
                for _, target in targets:
                    merge(target, patch)
    return docs


def by_kind(docs):
    out = {}
    for f, d in docs:
        out.setdefault(d["kind"], []).append((f, d))
    return out


def load_postgres_layout(root):
    """The overlay rendered, plus the StatefulSet kustomization and the overlay's example Secret under the
    keys _statefulset, _pg_service and _secret. Returns (docs, problems)."""
    k8s = pathlib.Path(root) / "deploy" / "k8s"
    overlay = k8s / "overlays" / "postgres"
    problems = []
    try:
        docs = by_kind(render_kustomization(overlay))
    except (OSError, ValueError, yaml.YAMLError) as e:
        return {}, [f"overlays/postgres: cannot render: {e}"]
    try:
        pg = by_kind(render_kustomization(k8s / "postgres"))
    except (OSError, ValueError, yaml.YAMLError) as e:
        return {}, [f"postgres: cannot render: {e}"]
    docs["_statefulset"] = pg.get("StatefulSet", [])
    docs["_pg_service"] = pg.get("Service", [])
    try:
        docs["_secret"] = [("secret.example.yaml", d) for d in
                           yaml.safe_load_all((overlay / "secret.example.yaml").read_text()) if d is not None]
    except (OSError, yaml.YAMLError) as e:
        problems.append(f"overlays/postgres/secret.example.yaml: {e}")
        docs["_secret"] = []
    return docs, problems


def parse_pg_uri(uri):
    """(user, host, port, database) of postgresql://user@host:port/db?..., or None."""
    m = re.match(r"^postgres(?:ql)?://(?:([^:@/]*)(?::[^@/]*)?@)?([^:/?]*)(?::(\d+))?/([^?]*)", uri)
    if not m:
        return None
    return m.group(1) or "", m.group(2), int(m.group(3) or 5432), m.group(4)


def check_postgres_store(docs, c, spec, config, need):
    """The PostgreSQL layout's store: URI and password from the Secret, the StatefulSet it points at."""
    env = {e["name"]: e for e in c.get("env", [])}
    store = env.get("FLAGS_model_store", {})
    ref = store.get("valueFrom", {}).get("secretKeyRef", {})
    if not need("value" not in store and ref.get("name") and ref.get("key"),
                "overlays/postgres: FLAGS_model_store must come from a Secret (valueFrom.secretKeyRef), "
                "not a literal in the manifest"):
        return
    secrets = [d for _, d in docs.get("_secret", []) if d.get("kind") == "Secret"]
    if not need(len(secrets) == 1 and secrets[0].get("metadata", {}).get("name") == ref["name"],
                f"overlays/postgres: secret.example.yaml does not show the Secret {ref['name']!r} the pods read"):
        return
    data = secrets[0].get("stringData", {})
    uri = str(data.get(ref["key"], ""))
    need(uri.startswith("postgresql://") or uri.startswith("postgres://"),
         f"overlays/postgres: the Secret's {ref['key']!r} is {uri!r}, not a postgresql:// URI")
    # The password: a file on a volume of that Secret, whose key exists.
    password_file = config.get("model_store_password_file", "")
    mounts = {m["mountPath"].rstrip("/"): m["name"] for m in c.get("volumeMounts", [])}
    volumes = {v["name"]: v for v in spec.get("volumes", [])}
    folder, _, key = password_file.rpartition("/")
    volume = volumes.get(mounts.get(folder, ""), {})
    if need(volume.get("secret", {}).get("secretName") == ref["name"],
            f"overlays/postgres: model_store_password_file {password_file!r} is not on a volume of the "
            f"Secret {ref['name']!r}"):
        need(key in data, f"overlays/postgres: the Secret has no key {key!r} for model_store_password_file")
        mode = volume["secret"].get("defaultMode", 0o644)
        need(mode & 0o044, f"overlays/postgres: the Secret volume's defaultMode {oct(mode)} is readable by "
                           f"neither the group (fsGroup) nor others")
    for v in spec.get("volumes", []):
        need("persistentVolumeClaim" not in v,
             f"overlays/postgres: volume {v['name']!r} still claims a PersistentVolumeClaim")
    need("podAffinity" not in spec.get("affinity", {}),
         "overlays/postgres: the pods still must share a node (podAffinity): nothing needs that any more")
    # The StatefulSet the example URI reaches.
    parsed = parse_pg_uri(uri)
    sts = docs.get("_statefulset", [])
    services = docs.get("_pg_service", [])
    if not (need(parsed is not None, f"overlays/postgres: cannot parse the example URI {uri!r}")
            and need(len(sts) == 1, f"postgres: expected one StatefulSet, found {len(sts)}")
            and need(len(services) == 1, f"postgres: expected one Service, found {len(services)}")):
        return
    user, host, port, database = parsed
    sts, service = sts[0][1], services[0][1]
    need(sts.get("apiVersion") == "apps/v1", f"postgres: StatefulSet apiVersion {sts.get('apiVersion')}")
    need(service["metadata"]["name"] == host,
         f"postgres: the Service is {service['metadata']['name']!r}, the example URI's host {host!r}")
    need(sts["spec"].get("serviceName") == service["metadata"]["name"],
         f"postgres: StatefulSet serviceName {sts['spec'].get('serviceName')!r} != the Service")
    pod = sts["spec"]["template"]
    labels = pod.get("metadata", {}).get("labels", {})
    selector = service["spec"].get("selector", {})
    need(selector and all(labels.get(k) == v for k, v in selector.items()),
         "postgres: the Service's selector does not match the StatefulSet's pods")
    pg = pod["spec"]["containers"][0]
    ports = {p.get("name"): p["containerPort"] for p in pg.get("ports", [])}
    service_ports = {p.get("port"): p.get("targetPort") for p in service["spec"].get("ports", [])}
    if need(port in service_ports, f"postgres: the Service has no port {port} (the example URI's)"):
        target = service_ports[port]
        need((ports.get(target) if isinstance(target, str) else target) == 5432,
             f"postgres: Service port {port} does not reach the container's 5432")
    pg_env = {e["name"]: e.get("value") for e in pg.get("env", [])}
    need(pg_env.get("POSTGRES_USER") == user,
         f"postgres: POSTGRES_USER {pg_env.get('POSTGRES_USER')!r} != the example URI's user {user!r}")
    need(pg_env.get("POSTGRES_DB") == database,
         f"postgres: POSTGRES_DB {pg_env.get('POSTGRES_DB')!r} != the example URI's database {database!r}")
    claims = {t["metadata"]["name"]: t for t in sts["spec"].get("volumeClaimTemplates", [])}
    data_mounts = [m for m in pg.get("volumeMounts", []) if m["name"] in claims]
    if need(len(data_mounts) == 1, "postgres: the data directory is not on a volumeClaimTemplate"):
        pgdata = pg_env.get("PGDATA") or data_mounts[0]["mountPath"]
        need(pgdata.startswith(data_mounts[0]["mountPath"].rstrip("/") + "/"),
             f"postgres: PGDATA {pgdata!r} is not a folder below the volume {data_mounts[0]['mountPath']!r} "
             f"(initdb refuses a volume root with lost+found)")
        need(claims[data_mounts[0]["name"]]["spec"].get("accessModes") == ["ReadWriteOnce"],
             "postgres: the data volume should be ReadWriteOnce")
    args = " ".join(str(a) for a in pg.get("args", []))
    need("fsync=off" not in args and "synchronous_commit=off" not in args,
         "postgres: fsync / synchronous_commit turned off: acknowledged registrations could be lost")


def check(docs, image_cf, defaults, image, kustomize_files, layout="sqlite"):
    """Returns the list of problems (empty when everything agrees). `layout`: "sqlite" (the base) or
    "postgres" (the overlay, with the StatefulSet)."""
    problems = []

    def need(cond, message):
        if not cond:
            problems.append(message)
        return cond

    expected = dict(EXPECTED_KINDS)
    if layout == "postgres":
        expected.pop("PersistentVolumeClaim")
        need(not docs.get("PersistentVolumeClaim"),
             "overlays/postgres: the model store volume's PersistentVolumeClaim is still there")
    for kind, api in expected.items():
        found = docs.get(kind, [])
        if need(len(found) == 1, f"{kind}: expected exactly one, found {len(found)}"):
            need(found[0][1]["apiVersion"] == api, f"{kind}: apiVersion {found[0][1]['apiVersion']}, expected {api}")
    if problems:
        return problems
    deployment = docs["Deployment"][0][1]
    service = docs["Service"][0][1]
    hpa = docs["HorizontalPodAutoscaler"][0][1]
    pvc = docs["PersistentVolumeClaim"][0][1] if layout == "sqlite" else None

    if kustomize_files is not None:
        resources = docs.get("Kustomization", [(None, {})])[0][1].get("resources", [])
        need(sorted(resources) == sorted(kustomize_files),
             f"kustomization.yaml: resources {sorted(resources)} != the manifests {sorted(kustomize_files)}")

    # The image's entry point reads FLAGS_<name> only for the names in --tryfromenv.
    entrypoint = image_cf["entrypoint"] or []
    need(bool(entrypoint) and entrypoint[0].endswith("discern-server"),
         f"Containerfile: ENTRYPOINT {entrypoint} does not run discern-server")
    fromenv = set()
    for arg in entrypoint[1:]:
        if arg.startswith("--tryfromenv=") or arg.startswith("--fromenv="):
            fromenv |= set(arg.split("=", 1)[1].split(","))
    for name in sorted(fromenv):
        need(name in defaults, f"Containerfile: --tryfromenv names {name!r}, which discern-server has no flag for")

    pod = deployment["spec"]["template"]
    spec = pod["spec"]
    containers = spec.get("containers", [])
    if not need(len(containers) == 1, f"Deployment: expected one container, found {len(containers)}"):
        return problems
    c = containers[0]

    # Effective configuration: server default < image ENV < Deployment env.
    config = dict(defaults)
    for source, env in (("Containerfile ENV", image_cf["env"]),
                        ("Deployment env", {e["name"]: str(e.get("value", "<from " + str(list(e.get(
                            "valueFrom", {"nothing": 0}))[0]) + ">")) for e in c.get("env", [])})):
        for key, value in env.items():
            if not key.startswith("FLAGS_"):
                continue
            name = key[len("FLAGS_"):]
            if need(name in defaults, f"{source}: {key} is not a discern-server flag"):
                need(name in fromenv, f"{source}: {key} is set but the ENTRYPOINT's --tryfromenv does not read it")
                config[name] = value
    need(not c.get("args") and not c.get("command"),
         "Deployment: the container sets command/args; configure by env so that this check sees the values")

    port = int(config["port"])
    metrics_port = int(config["metrics_port"])
    need(port == int(defaults["port"]), f"gRPC port {port} != the server's default --port {defaults['port']}")
    need(config["host"] in ("0.0.0.0", "[::]", "::"),
         f"host {config['host']!r}: the server must listen on all interfaces for probes and the Service")
    need(metrics_port > 0, f"metrics_port {metrics_port}: the pod should serve /metrics on a fixed port")
    need(port in image_cf["expose"], f"Containerfile: EXPOSE {image_cf['expose']} lacks the gRPC port {port}")
    need(metrics_port in image_cf["expose"],
         f"Containerfile: EXPOSE {image_cf['expose']} lacks the metrics port {metrics_port}")
    ports = {p.get("name"): p["containerPort"] for p in c.get("ports", [])}
    need(ports.get("grpc") == port, f"Deployment: containerPort 'grpc' is {ports.get('grpc')}, the server's is {port}")
    need(ports.get("metrics") == metrics_port,
         f"Deployment: containerPort 'metrics' is {ports.get('metrics')}, the server's is {metrics_port}")
    annotations = pod.get("metadata", {}).get("annotations", {})
    if "prometheus.io/port" in annotations:
        need(str(annotations["prometheus.io/port"]) == str(metrics_port),
             f"Deployment: prometheus.io/port {annotations['prometheus.io/port']} != metrics port {metrics_port}")

    need(c.get("image") == image, f"Deployment: image {c.get('image')!r} != {image!r} (deploy/image.env)")

    for probe_name in ("readinessProbe", "livenessProbe", "startupProbe"):
        probe = c.get(probe_name)
        if probe_name != "startupProbe" and not need(probe is not None, f"Deployment: no {probe_name}"):
            continue
        if probe is None:
            continue
        grpc = probe.get("grpc")
        if need(isinstance(grpc, dict), f"Deployment: {probe_name} is not a native gRPC probe"):
            need(grpc.get("port") == port, f"Deployment: {probe_name} port {grpc.get('port')} != gRPC port {port}")
            need("service" in grpc and grpc["service"] == "",
                 f"Deployment: {probe_name} service {grpc.get('service')!r}: the server's overall health is \"\"")

    grace = float(config["shutdown_grace_s"])
    termination = spec.get("terminationGracePeriodSeconds", 30)
    need(termination >= grace + 1,
         f"Deployment: terminationGracePeriodSeconds {termination} < shutdown_grace_s {grace} + 1 s margin")

    # Connections must age, or gRPC clients never re-resolve the headless Service and pods the HPA adds get
    # no traffic from clients already connected; an hour at most, so that they do within one.
    age = float(config.get("max_connection_age_s", 0))
    need(0 < age <= 3600,
         f"max_connection_age_s {age}: must be in (0, 3600] so that clients re-resolve onto new pods")

    resources = c.get("resources", {})
    for part in ("requests", "limits"):
        for what in ("cpu", "memory"):
            need(what in resources.get(part, {}), f"Deployment: resources.{part}.{what} missing")

    # SQLite: the model store file lies on the PVC-backed volume, which the image declares as a VOLUME, and
    # (ReadWriteOnce) every replica must run on the node that mounts it.
    # PostgreSQL: the URI and password from a Secret, no volume, no affinity (check_postgres_store).
    store = config["model_store"]
    mounts = {m["name"]: m["mountPath"] for m in c.get("volumeMounts", [])}
    volumes = {v["name"]: v for v in spec.get("volumes", [])}
    holder = [n for n, p in mounts.items() if store.startswith(p.rstrip("/") + "/")]
    if layout == "postgres":
        check_postgres_store(docs, c, spec, config, need)
    elif need(len(holder) == 1, f"Deployment: no volumeMount holds model_store {store}"):
        claim = volumes.get(holder[0], {}).get("persistentVolumeClaim", {}).get("claimName")
        need(claim == pvc["metadata"]["name"],
             f"Deployment: the model store volume claims {claim!r}, the PVC is {pvc['metadata']['name']!r}")
        need(mounts[holder[0]] in image_cf["volume"],
             f"Containerfile: VOLUME {image_cf['volume']} lacks the model store folder {mounts[holder[0]]}")
        affinity = spec.get("affinity", {}).get("podAffinity", {}).get(
            "requiredDuringSchedulingIgnoredDuringExecution", [])
        need(any(t.get("topologyKey") == "kubernetes.io/hostname" for t in affinity),
             "Deployment: the replicas share a ReadWriteOnce volume but no required podAffinity keeps them on "
             "one node")

    uid = (image_cf["user"] or "").split(":")[0]
    need(uid.isdigit() and uid != "0", f"Containerfile: USER {image_cf['user']!r} is not a numeric non-root uid")
    security = spec.get("securityContext", {})
    need(security.get("runAsNonRoot") is True, "Deployment: securityContext.runAsNonRoot is not true")
    need(str(security.get("runAsUser")) == uid,
         f"Deployment: runAsUser {security.get('runAsUser')} != the image's user {uid}")
    need("discern-client" in (image_cf["healthcheck"] or "") and " health" in (image_cf["healthcheck"] or ""),
         "Containerfile: HEALTHCHECK does not use `discern-client health`")

    labels = pod.get("metadata", {}).get("labels", {})
    selector = deployment["spec"].get("selector", {}).get("matchLabels", {})
    need(selector and all(labels.get(k) == v for k, v in selector.items()),
         "Deployment: selector does not match the pod template's labels")
    need(service["spec"].get("clusterIP") == "None", "Service: not headless (clusterIP: None)")
    service_selector = service["spec"].get("selector", {})
    need(service_selector and all(labels.get(k) == v for k, v in service_selector.items()),
         "Service: selector does not match the pods")
    by_name = {"grpc": port, "metrics": metrics_port}
    for p in service["spec"].get("ports", []):
        target = p.get("targetPort", p.get("port"))
        target_port = ports.get(target) if isinstance(target, str) else target
        if p.get("name") in by_name:
            need(target_port == by_name[p["name"]] and p.get("port") == by_name[p["name"]],
                 f"Service: port {p.get('name')} is {p.get('port')} -> {target}, the server's is {by_name[p['name']]}")
    need("grpc" in {p.get("name") for p in service["spec"].get("ports", [])}, "Service: no port named grpc")

    target = hpa["spec"].get("scaleTargetRef", {})
    need(target.get("kind") == "Deployment" and target.get("name") == deployment["metadata"]["name"],
         f"HorizontalPodAutoscaler: scaleTargetRef {target} is not the Deployment")
    cpu = [m for m in hpa["spec"].get("metrics", [])
           if m.get("type") == "Resource" and m.get("resource", {}).get("name") == "cpu"]
    need(len(cpu) == 1, "HorizontalPodAutoscaler: no CPU resource metric")
    need(1 <= hpa["spec"].get("minReplicas", 1) <= hpa["spec"].get("maxReplicas", 0),
         "HorizontalPodAutoscaler: minReplicas/maxReplicas out of order")
    return problems


def mutations():
    """(description, function that breaks one field of the docs or the image) for --self-test."""

    def dep(docs):
        return docs["Deployment"][0][1]

    def ctr(docs):
        return dep(docs)["spec"]["template"]["spec"]["containers"][0]

    def env(docs, name, value):
        for e in ctr(docs)["env"]:
            if e["name"] == name:
                e["value"] = value

    return [
        ("gRPC port moved in env", lambda d, i: env(d, "FLAGS_port", "50052")),
        ("containerPort differs", lambda d, i: ctr(d)["ports"][0].update(containerPort=50099)),
        ("probe port differs", lambda d, i: ctr(d)["readinessProbe"]["grpc"].update(port=50099)),
        ("probe service named", lambda d, i: ctr(d)["livenessProbe"]["grpc"].update(service="discern.v1.Discern")),
        ("probe not gRPC", lambda d, i: ctr(d).update(livenessProbe={"tcpSocket": {"port": 50051}})),
        ("grace too short", lambda d, i: dep(d)["spec"]["template"]["spec"].update(terminationGracePeriodSeconds=10)),
        ("server grace raised", lambda d, i: env(d, "FLAGS_shutdown_grace_s", "30")),
        ("image renamed", lambda d, i: ctr(d).update(image="discern:latest")),
        ("unknown flag in env", lambda d, i: ctr(d)["env"].append({"name": "FLAGS_prot", "value": "1"})),
        ("loopback host", lambda d, i: env(d, "FLAGS_host", "127.0.0.1")),
        ("EXPOSE lacks port", lambda d, i: i.update(expose=[9464])),
        ("service not headless", lambda d, i: d["Service"][0][1]["spec"].update(clusterIP="10.0.0.1")),
        ("store off the volume", lambda d, i: env(d, "FLAGS_model_store", "/tmp/models.db")),
        ("limits missing", lambda d, i: ctr(d)["resources"].pop("limits")),
        ("HPA targets another", lambda d, i: d["HorizontalPodAutoscaler"][0][1]["spec"]["scaleTargetRef"].update(
            name="other")),
        ("root user", lambda d, i: i.update(user="root")),
        ("connection age off", lambda d, i: env(d, "FLAGS_max_connection_age_s", "0")),
        ("affinity dropped", lambda d, i: dep(d)["spec"]["template"]["spec"].pop("affinity")),
    ]


def postgres_mutations():
    """The same for the PostgreSQL layout."""

    def dep(docs):
        return docs["Deployment"][0][1]

    def pod(docs):
        return dep(docs)["spec"]["template"]["spec"]

    def ctr(docs):
        return pod(docs)["containers"][0]

    def env(docs, name):
        return [e for e in ctr(docs)["env"] if e["name"] == name][0]

    def sts(docs):
        return docs["_statefulset"][0][1]

    def sts_env(docs, name, value):
        for e in sts(docs)["spec"]["template"]["spec"]["containers"][0]["env"]:
            if e["name"] == name:
                e["value"] = value

    def pvc_kept(docs, image):
        docs["PersistentVolumeClaim"] = [("pvc.yaml", {"apiVersion": "v1", "kind": "PersistentVolumeClaim",
                                                       "metadata": {"name": "discern-models"}})]

    def literal_store(docs, image):
        e = env(docs, "FLAGS_model_store")
        e.pop("valueFrom")
        e["value"] = "postgresql://discern:secret@db/discern"

    return [
        ("PVC kept", pvc_kept),
        ("affinity kept", lambda d, i: pod(d).update(affinity={"podAffinity": {
            "requiredDuringSchedulingIgnoredDuringExecution": [{"topologyKey": "kubernetes.io/hostname"}]}})),
        ("store literal in env", literal_store),
        ("other secret", lambda d, i: env(d, "FLAGS_model_store")["valueFrom"]["secretKeyRef"].update(
            name="other")),
        ("password off the secret", lambda d, i: env(d, "FLAGS_model_store_password_file").update(
            value="/tmp/password")),
        ("secret unreadable", lambda d, i: [v for v in pod(d)["volumes"] if "secret" in v][0]["secret"].update(
            defaultMode=0o400)),
        ("URI not postgresql", lambda d, i: d["_secret"][0][1]["stringData"].update(uri="/var/lib/models.db")),
        ("URI host elsewhere", lambda d, i: d["_secret"][0][1]["stringData"].update(
            uri="postgresql://discern@db.other:5432/discern")),
        ("database renamed", lambda d, i: sts_env(d, "POSTGRES_DB", "models")),
        ("PGDATA on the volume root", lambda d, i: sts_env(d, "PGDATA", "/var/lib/postgresql/data")),
        ("fsync off", lambda d, i: sts(d)["spec"]["template"]["spec"]["containers"][0]["args"].extend(
            ["-c", "fsync=off"])),
        ("service port moved", lambda d, i: d["_pg_service"][0][1]["spec"]["ports"][0].update(port=5433)),
    ]


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--root", required=True, help="the repository top")
    parser.add_argument("--server", required=True, help="the discern-server binary (its --helpfull)")
    parser.add_argument("--self-test", action="store_true", help="check that each check catches its mistake")
    args = parser.parse_args()
    root = pathlib.Path(args.root)
    k8s_dir = root / "deploy" / "k8s"

    defaults = server_defaults(args.server)
    for flag in ("host", "port", "metrics_port", "model_store", "shutdown_grace_s", "max_connection_age_s"):
        if flag not in defaults:
            print(f"FAIL: discern-server --helpfull shows no default for --{flag}")
            return 1
    image_env = (root / "deploy" / "image.env").read_text()
    image = re.search(r"^image=(\S+)", image_env, re.M).group(1)
    image_cf = parse_containerfile(root / "deploy" / "Containerfile")
    docs, problems = load_manifests(k8s_dir)
    kustomize = None
    if (k8s_dir / "kustomization.yaml").exists():
        kustomize = [f.name for f in sorted(k8s_dir.glob("*.yaml")) if f.name != "kustomization.yaml"]

    pg_docs, pg_problems = load_postgres_layout(root)

    if args.self_test:
        if (problems or check(docs, image_cf, defaults, image, kustomize) or pg_problems
                or check(pg_docs, image_cf, defaults, image, None, "postgres")):
            print("FAIL: the manifests themselves do not pass; run without --self-test")
            return 1
        missed = total = 0
        for layout, base, kust, cases in (("sqlite", docs, kustomize, mutations()),
                                          ("postgres", pg_docs, None, postgres_mutations())):
            for what, mutate in cases:
                d, i = copy.deepcopy(base), copy.deepcopy(image_cf)
                mutate(d, i)
                found = check(d, i, defaults, image, kust, layout)
                print(f"{'ok  ' if found else 'MISS'} - {layout}: {what}: {found[0] if found else 'not detected'}")
                missed += not found
                total += 1
        print(f"{total - missed} passed, {missed} failed")
        return 1 if missed else 0

    problems += check(docs, image_cf, defaults, image, kustomize)
    pg_problems += check(pg_docs, image_cf, defaults, image, None, "postgres") if pg_docs else []
    print(f"server defaults: port={defaults['port']} metrics_port={defaults['metrics_port']} "
          f"shutdown_grace_s={defaults['shutdown_grace_s']} max_connection_age_s={defaults['max_connection_age_s']}; "
          f"image {image}")
    for kind, found in sorted(docs.items()):
        print(f"parsed {kind} {found[0][1].get('metadata', {}).get('name', '')} ({found[0][0]})")
    for kind, found in sorted(pg_docs.items()):
        for f, d in found:
            print(f"rendered overlays/postgres: {d.get('kind')} {d.get('metadata', {}).get('name', '')} ({f})")
    for p in problems:
        print(f"FAIL: sqlite layout: {p}")
    for p in pg_problems:
        print(f"FAIL: postgres layout: {p}")
    both = len(problems) + len(pg_problems)
    print("k8s_check: " + ("all fields agree in both layouts" if not both else f"{both} problem(s)"))
    return 1 if both else 0


if __name__ == "__main__":
    sys.exit(main())
