"""bench/catalogue_heldout.py: which catalogue entries become held-out models, with which
labels, on a small catalogue written here in the package's own format."""

import csv
import importlib.util
import json
import subprocess
import sys
import tempfile
import unittest
import zipfile
from pathlib import Path

SCRIPT = Path(__file__).resolve().parents[2] / "bench" / "catalogue_heldout.py"
spec = importlib.util.spec_from_file_location("catalogue_heldout", SCRIPT)
heldout = importlib.util.module_from_spec(spec)
spec.loader.exec_module(heldout)

# A unit cube, as a catalogue OBJ.
CUBE = "".join(f"v {x} {y} {z}\n" for x in (0, 1) for y in (0, 1) for z in (0, 1)) + \
    "f 1 2 4 3\nf 5 6 8 7\nf 1 2 6 5\nf 3 4 8 7\nf 1 3 7 5\nf 2 4 8 6\n"


def shared_labels(models):
    return {"about": "", "tolerance_deg": 25, "rules": {}, "hidden": "", "models": models}


class CategoryTest(unittest.TestCase):
    def test_names_that_say_the_category(self):
        cases = {"Armchair": "armchair", "Oak chair": "chair", "Bar stool": "stool",
                 "Corner sofa": "sofa", "Futon couch": "sofa", "Bunk bed": "bed",
                 "Glass table": "table", "Desk": "table", "Bookcase": "shelf",
                 "Coffee cup": "cup", "Coffee mug": "mug", "Beer glass": "glass",
                 "Wine bottle": "bottle", "Vase": "vase", "Soccer ball": "ball",
                 "Park trashcan": "bin", "Oval plate": "plate"}
        for name, category in cases.items():
            self.assertEqual(heldout.category_of(name), category, name)

    def test_names_that_mention_a_category_but_are_something_else(self):
        for name in ["Bedside table", "Cup cake", "Desk lamp", "Basketball net", "Spray bottle",
                     "Plate, glass and cutlery", "Glass door cabinet", "Wheelchair",
                     "Pool table", "Bowl with fruits", "Sunglasses", "Radiator"]:
            self.assertIsNone(heldout.category_of(name), name)

    def test_labels_by_category(self):
        labels = shared_labels({
            "a": {"category": "chair", "affordances": {"sittable": "upright", "rollable": "never"}},
            "b": {"category": "chair", "affordances": {"sittable": "upright", "rollable": "never"}},
            "c": {"category": "glass", "affordances": {"rollable": "side", "containment": "upright"}},
            "d": {"category": "glass", "affordances": {"rollable": "never", "containment": "upright"}},
            "e": {"category": "bin", "affordances": {"rollable": "side", "containment": "upright"}},
            "f": {"category": "ball", "affordances": {"rollable": "any"}},
        })
        rules = heldout.category_labels(labels)
        self.assertEqual(rules["chair"], {"sittable": "upright", "rollable": "never"})
        # The shared glasses disagree; one shared bin alone does not say whether bins roll.
        self.assertEqual(rules["glass"], {"rollable": "uncertain", "containment": "upright"})
        self.assertEqual(rules["bin"], {"rollable": "uncertain", "containment": "upright"})
        self.assertEqual(rules["ball"], {"rollable": "any"})


class CatalogueTest(unittest.TestCase):
    def test_a_catalogue_becomes_a_data_folder(self):
        with tempfile.TemporaryDirectory() as tmp:
            tmp = Path(tmp)
            properties = "\n".join([
                # Kept: a chair 50 x 50 x 100 cm whose OBJ is a unit cube stretched by nobody.
                "id#1=x#c1", "name#1=Oak chair", "model#1=/lib/oak/oak.obj",
                "width#1=100", "depth#1=100", "height#1=100", "creator#1=Someone",
                "dropOnTopElevation#1=45",
                # Shared already.
                "name#2=Chair", "model#2=/lib/plasticChair/plasticChair.obj",
                "width#2=100", "depth#2=100", "height#2=100",
                # Rotated by the catalogue, stretched by it, and not a category.
                "name#3=Chair", "model#3=/lib/turned/turned.obj", "width#3=100",
                "depth#3=100", "height#3=100", "modelRotation#3=1 0 0 0 0 1 0 -1 0",
                "name#4=Table", "model#4=/lib/long/long.obj", "width#4=300",
                "depth#4=100", "height#4=100",
                "name#5=Radiator", "model#5=/lib/rad/rad.obj", "width#5=100",
                "depth#5=100", "height#5=100"])
            sh3f = tmp / "sh3f"
            sh3f.mkdir()
            for stem in heldout.LIBRARIES:
                with zipfile.ZipFile(sh3f / f"{stem}.sh3f", "w") as z:
                    z.writestr("PluginFurnitureCatalog.properties",
                               properties if stem == "BlendSwap-CC-0" else "")
                    if stem == "BlendSwap-CC-0":
                        for folder in ("oak", "plasticChair", "turned", "long", "rad"):
                            z.writestr(f"lib/{folder}/{folder}.obj", CUBE)
                        z.writestr("lib/oak/oak.mtl", "newmtl wood\nKd 0.5 0.3 0.1\n")
            shared = tmp / "shared"
            (shared / "meshes" / "furniture").mkdir(parents=True)
            (shared / "labels").mkdir()
            (shared / "meshes" / "furniture" / "manifest.csv").write_text(
                "file,category\nchair/bs-cc-0__plasticChair.obj,chair\n")
            (shared / "labels" / "affordances.json").write_text(json.dumps(shared_labels({
                "furniture/chair/bs-cc-0__plasticChair.obj": {
                    "category": "chair",
                    "affordances": {"sittable": "upright", "unstable": "computed"}}})))
            out = tmp / "out"
            run = subprocess.run([sys.executable, str(SCRIPT), str(out), "--sh3f-dir", str(sh3f),
                                  "--shared", str(shared)], capture_output=True, text=True)
            self.assertEqual(run.returncode, 0, run.stderr)
            self.assertIn("1 held-out models", run.stdout)
            for why in ("shared: 1", "rotated by the catalogue: 1", "stretched by the catalogue: 1"):
                self.assertIn(f"left out, {why}", run.stdout)
            with open(out / "meshes" / "furniture" / "manifest.csv", newline="") as f:
                rows = list(csv.DictReader(f))
            self.assertEqual(len(rows), 1)
            row = rows[0]
            self.assertEqual(row["file"], "chair/bs-cc-0__oak/bs-cc-0__oak.obj")
            self.assertEqual((row["category"], row["license"], row["creator"], row["up_axis"]),
                             ("chair", "CC0-1.0", "Someone", "+Y"))
            self.assertEqual((row["scale_to_m"], row["height_m"], row["top_surface_height_m"]),
                             ("1", "1.000", "0.450"))
            self.assertEqual((row["vertices"], row["faces"]), ("8", "6"))
            folder = out / "meshes" / "furniture" / "chair" / "bs-cc-0__oak"
            self.assertEqual(sorted(p.name for p in folder.iterdir()), ["bs-cc-0__oak.obj", "oak.mtl"])
            labels = json.loads((out / "labels" / "affordances.json").read_text())
            self.assertEqual(labels["models"], {"furniture/chair/bs-cc-0__oak/bs-cc-0__oak.obj": {
                "category": "chair", "up_axis": "+Y",
                "affordances": {"sittable": "upright", "rollable": "uncertain",
                                "unstable": "computed"}}})


if __name__ == "__main__":
    unittest.main()
