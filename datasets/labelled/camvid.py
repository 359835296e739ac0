"""CamVid-style layout reader (SegNet's 11-class release): `<root>/<split>.txt` lists `image label` pairs,
paths relative to `<root>`; label images hold class ids mapped to motion attributes by a class map
(`datasets/labelled/class_maps/camvid.yaml` by default).
"""

from __future__ import annotations

from pathlib import Path

from mdvio.datasets.labelled.images import PairListSplit
from mdvio.datasets.labelled.motion_labels import class_map_lut
from mdvio.errors import InputError


def read_pair_list(root: Path, split: str) -> list[tuple[Path, Path]]:
    """The `(image, label)` paths listed in `<root>/<split>.txt`.

    Raises:
        InputError: when the list is missing or unreadable, a line is not two paths, or a listed file is missing.
    """
    list_path = root / f"{split}.txt"
    try:
        lines = list_path.read_text(encoding="utf-8").splitlines()
    except (OSError, UnicodeDecodeError) as err:
        raise InputError(f"{list_path}: cannot read the pair list ({err})") from err
    pairs = []
    for number, line in enumerate(lines, 1):
        if not line.strip():
            continue
        fields = line.split()
        if len(fields) != 2:
            raise InputError(f"{list_path}:{number}: expected 'image label', got {line!r}")
        image, label = root / fields[0], root / fields[1]
        for path in (image, label):
            if not path.is_file():
                raise InputError(f"{list_path}:{number}: {path} not found")
        pairs.append((image, label))
    return pairs


class CamVidMotion(PairListSplit):
    """Indexable CamVid-style split: `ds[i] -> (gray (H, W) uint8, motion labels (H, W) uint8)`."""

    def __init__(self, root: str | Path, split: str = "train", scale: float = 1.0, class_map: str = "camvid"):
        super().__init__(read_pair_list(Path(root), split), class_map_lut(class_map), scale)
