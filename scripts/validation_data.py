"""Where the shared validation data live: $ISPHDEM_SHARED/validation if set, else the shared/
folder beside the repository (as on the developers' machines and in CI)."""
import os
import pathlib

ROOT = pathlib.Path(__file__).resolve().parents[1]


def validation_file(name):
    base = pathlib.Path(os.environ["ISPHDEM_SHARED"]) if "ISPHDEM_SHARED" in os.environ \
        else ROOT.parent / "shared"
    path = base / "validation" / name
    if not path.exists():
        raise FileNotFoundError(f"{path}: validation data not found; put shared/ beside the "
                                f"repository or set ISPHDEM_SHARED to the shared folder")
    return path
