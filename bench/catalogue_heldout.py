#!/usr/bin/env python3
"""A held-out mesh set nobody tuned on: the furniture and tableware of Debian's
sweethome3d-furniture package that are not among the 50 shared meshes.

The shared furniture meshes (../shared/data/meshes/furniture) were taken from this package; its
libraries hold some 800 more models. This picks those whose catalogue name says they belong to
one of the shared categories (chair, armchair, sofa, stool, bench, bed, table, shelf, cup, mug,
glass, bottle, bowl, vase, ball, barrel, bin, plate), leaves out the shared ones, and writes a
data folder in the shared layout, so that the benchmarks read it as they read the shared one:

  OUT/meshes/furniture/manifest.csv   file, category, name, licence, creator, up_axis (+Y),
                                      scale_to_m (from the catalogue's true height), true sizes
  OUT/meshes/furniture/CATEGORY/LIB__MODEL/LIB__MODEL.obj   each model's OBJ, its MTL and textures
  OUT/labels/affordances.json         labels by category: where every shared model of the
                                      category has the same rule for an affordance, that rule;
                                      where they differ (the shape decides: a glass that rolls
                                      on its side or not; whether a one-model category's
                                      thing rolls), "uncertain", left out of scoring

Models the catalogue rotates into place (modelRotation), or stretches out of their proportions
(the catalogue's width or depth more than 10% from the OBJ's at the height's scale), are left
out: their up axis or scale would be a guess.

Usage: catalogue_heldout.py OUT [--sh3f-dir DIR] [--shared DATA]
  DIR: the package's .sh3f files (default /usr/share/sweethome3d/furniture; without root:
  apt-get download sweethome3d-furniture && dpkg-deb -x sweethome3d-furniture_*.deb X, then
  X/usr/share/sweethome3d/furniture).
"""

import argparse
import csv
import json
import re
import sys
import zipfile
from collections import defaultdict
from pathlib import Path

LIBRARIES = {  # file stem -> (the shared manifest's prefix, licence)
    "BlendSwap-CC-0": ("bs-cc-0", "CC0-1.0"),
    "BlendSwap-CC-BY": ("bs-cc-by", "CC-BY-3.0"),
    "KatorLegaz": ("katorlegaz", "CC-BY-3.0-US"),
    "Scopia": ("scopia", "CC-BY-3.0"),
}

# Names that mention a category word but are something else.
NOT_OBJECTS = re.compile(
    r"lamp|light|cabinet|\bfan\b|tennis|pool table|football table|ottoman|wheelchair|"
    r"high chair|bedside|changing table|technical table|workbench|abdominal|piano|cake|"
    r"sunglasses|glasses|cutlery|glass door|punching|shower|lantern|tray|coffee (machine|"
    r"maker|brewer|press)|tablecloth|spray|tablet|\bnet\b|with (fruits|salad)")

# (category, pattern on the lower-case name), the first that matches.
CATEGORIES = [
    ("armchair", r"armchair"),
    ("chair", r"chair"),
    ("stool", r"stool"),
    ("bench", r"\bbench\b"),
    ("sofa", r"sofa|couch"),
    ("bed", r"\bbed\b"),
    ("table", r"\btable\b|\bdesk\b"),
    ("shelf", r"shel(f|ves)|bookcase"),
    ("cup", r"\bcup\b"),
    ("mug", r"\bmug\b"),
    ("glass", r"\bglass\b"),
    ("bottle", r"bottle"),
    ("bowl", r"\bbowl\b"),
    ("vase", r"\bvase\b"),
    ("ball", r"basketball|soccer ball"),
    ("barrel", r"barrel"),
    ("bin", r"trash ?can|dustbin|recycling bin"),
    ("plate", r"\bplate\b"),
]


def category_of(name):
    lower = name.lower()
    if NOT_OBJECTS.search(lower):
        return None
    for category, pattern in CATEGORIES:
        if re.search(pattern, lower):
            return category
    return None


def catalogue_entries(archive):
    """The catalogue's entries: index -> {key: value} from PluginFurnitureCatalog.properties."""
    text = archive.read("PluginFurnitureCatalog.properties").decode("latin-1")
    entries = defaultdict(dict)
    for line in text.splitlines():
        match = re.match(r"^([A-Za-z]+)#(\d+)=(.*)$", line)
        if match:
            entries[int(match.group(2))][match.group(1)] = match.group(3).strip()
    return entries


def obj_extents(text):
    """The OBJ's vertex count, face count and its extents along x, y, z."""
    low, high, vertices, faces = [float("inf")] * 3, [float("-inf")] * 3, 0, 0
    for line in text.splitlines():
        if line.startswith("v "):
            parts = line.split()
            try:
                xyz = [float(parts[1]), float(parts[2]), float(parts[3])]
            except (IndexError, ValueError):
                continue
            vertices += 1
            low = [min(a, b) for a, b in zip(low, xyz)]
            high = [max(a, b) for a, b in zip(high, xyz)]
        elif line.startswith("f "):
            faces += 1
    return vertices, faces, [h - l for h, l in zip(high, low)]


def category_labels(shared_labels):
    """Per category and affordance: the rule every shared model of the category has, else
    "uncertain". Whether a thing rolls is its shape's, not its category's (a bin may be round
    or square): rollable is taken only where at least two shared models agree, or for balls."""
    rules, models = defaultdict(dict), defaultdict(int)
    for model in shared_labels["models"].values():
        models[model["category"]] += 1
        for affordance, rule in model["affordances"].items():
            seen = rules[model["category"]]
            if affordance not in seen:
                seen[affordance] = rule
            elif seen[affordance] != rule:
                seen[affordance] = "uncertain"
    for category, seen in rules.items():
        if models[category] < 2 and category != "ball":
            seen["rollable"] = "uncertain"
    return rules


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("out", type=Path)
    parser.add_argument("--sh3f-dir", type=Path, default=Path("/usr/share/sweethome3d/furniture"))
    parser.add_argument("--shared", type=Path,
                        default=Path(__file__).resolve().parent.parent.parent / "shared" / "data")
    args = parser.parse_args()
    shared_manifest = args.shared / "meshes" / "furniture" / "manifest.csv"
    with open(shared_manifest, newline="") as f:
        shared = {Path(row["file"]).stem for row in csv.DictReader(f)}
    with open(args.shared / "labels" / "affordances.json") as f:
        shared_labels = json.load(f)
    labels_of = category_labels(shared_labels)
    furniture = args.out / "meshes" / "furniture"
    furniture.mkdir(parents=True, exist_ok=True)
    rows, models, skipped = [], {}, defaultdict(list)
    for stem, (prefix, licence) in LIBRARIES.items():
        path = args.sh3f_dir / f"{stem}.sh3f"
        if not path.exists():
            sys.exit(f"no {path}: install sweethome3d-furniture or give --sh3f-dir (see --help)")
        with zipfile.ZipFile(path) as archive:
            names = set(archive.namelist())
            for index, entry in sorted(catalogue_entries(archive).items()):
                category = category_of(entry.get("name", ""))
                model = entry.get("model", "").lstrip("/")
                if category is None or not model.endswith(".obj") or model not in names:
                    continue
                folder = Path(model).parent
                key = f"{prefix}__{Path(model).stem}"
                if key in shared or f"{prefix}__{folder.name}" in shared:
                    skipped["shared"].append(key)
                    continue
                if "modelRotation" in entry:
                    skipped["rotated by the catalogue"].append(key)
                    continue
                width, depth, height = (float(entry[k]) / 100 for k in ("width", "depth", "height"))
                vertices, faces, extent = obj_extents(archive.read(model).decode("latin-1"))
                if vertices == 0 or extent[1] <= 0:
                    skipped["no vertices"].append(key)
                    continue
                scale = height / extent[1]
                if (abs(extent[0] * scale - width) > 0.1 * width or
                        abs(extent[2] * scale - depth) > 0.1 * depth):
                    skipped["stretched by the catalogue"].append(key)
                    continue
                target = furniture / category / f"{prefix}__{folder.name}"
                # The OBJ is renamed LIB__MODEL.obj (the model's name when registered: two
                # libraries have a bookcase.obj); its MTL and textures keep their names.
                for member in names:
                    if member.startswith(str(folder) + "/") and not member.endswith("/"):
                        out = target / Path(member).relative_to(folder)
                        if member == model:
                            out = target / f"{key}.obj"
                        out.parent.mkdir(parents=True, exist_ok=True)
                        out.write_bytes(archive.read(member))
                file = str((target / f"{key}.obj").relative_to(furniture))
                elevation = float(entry.get("dropOnTopElevation", "-1"))
                top = "" if elevation < 0 else f"{elevation / 100 if elevation > 1 else elevation * height:.3f}"
                rows.append([file, category, entry.get("name", ""), licence,
                             entry.get("creator", stem), "+Y", f"{scale:.6g}", f"{width:.3f}",
                             f"{depth:.3f}", f"{height:.3f}", top, vertices, faces])
                affordances = dict(labels_of[category])
                affordances["unstable"] = "computed"
                models[f"furniture/{file}"] = {"category": category, "up_axis": "+Y",
                                               "affordances": affordances}
    with open(furniture / "manifest.csv", "w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(["file", "category", "name", "license", "creator", "up_axis",
                         "scale_to_m", "width_m", "depth_m", "height_m",
                         "top_surface_height_m", "vertices", "faces"])
        writer.writerows(rows)
    labels = {key: shared_labels[key] for key in ("about", "tolerance_deg", "rules", "hidden")}
    labels["models"] = models
    (args.out / "labels").mkdir(parents=True, exist_ok=True)
    with open(args.out / "labels" / "affordances.json", "w") as f:
        json.dump(labels, f, indent=1)
    per_category = defaultdict(int)
    for row in rows:
        per_category[row[1]] += 1
    print(f"{len(rows)} held-out models in {furniture / 'manifest.csv'}:",
          ", ".join(f"{c} {n}" for c, n in sorted(per_category.items())))
    for why, keys in sorted(skipped.items()):
        print(f"left out, {why}: {len(keys)}")


if __name__ == "__main__":
    main()
