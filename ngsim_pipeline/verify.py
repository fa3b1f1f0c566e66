"""A build's files checked against its manifest's sha256, before anything reads them.

``model/`` checks the same on its own (``model.shards.verify_files``): it imports nothing
from this package.
"""

from __future__ import annotations

from pathlib import Path

from ngsim_pipeline.atomic import file_sha256
from ngsim_pipeline.errors import NgsimError
from ngsim_pipeline.manifest import MANIFEST_NAME, read_manifest

#: The manifest's lists of files, each entry ``{"name", "rows", "sha256"}``.
FILE_LISTS = ("shards", "tracks")
DAMAGED = "the build is damaged; rebuild it"


def verify_build_files(build_dir: Path) -> None:
    """An NgsimError naming the first file of ``build_dir`` that its manifest does not vouch for.

    Each file a manifest list names must exist with that sha256, and each ``part-*.parquet``
    in the list's folder must be named by the list.
    """
    build_dir = Path(build_dir)
    manifest = read_manifest(build_dir)
    for kind in FILE_LISTS:
        listed = manifest.get(kind)
        if listed is None:
            continue
        try:
            expected = {build_dir / entry["name"]: str(entry["sha256"]) for entry in listed}
        except (TypeError, KeyError):
            raise NgsimError(
                f"{build_dir / MANIFEST_NAME}: {kind} entries need a name and a sha256"
            ) from None
        folders = {path.parent for path in expected} or {build_dir / kind}
        for folder in sorted(folders):
            for path in sorted(folder.glob("part-*.parquet")):
                if path not in expected:
                    raise NgsimError(f"{path}: not listed in the manifest's {kind}: {DAMAGED}")
        for path, sha in expected.items():
            try:
                found = file_sha256(path)
            except FileNotFoundError:
                raise NgsimError(f"{path}: listed in the manifest but missing: {DAMAGED}") from None
            except OSError as exc:
                raise NgsimError(f"{path}: cannot be read ({exc.strerror or exc})") from None
            if found != sha:
                raise NgsimError(f"{path}: does not match the manifest's sha256: {DAMAGED}")
