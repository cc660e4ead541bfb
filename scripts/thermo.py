"""Read LIGGGHTS thermo blocks from a log file into numpy arrays keyed by column name."""
import numpy as np


def read_thermo(path, block=-1):
    """Columns of one thermo block (default: the last run) as {name: array}."""
    blocks, header, rows = [], None, []
    for line in open(path, errors="replace"):  # LIGGGHTS error tips may not be UTF-8
        words = line.split()
        if words[:1] == ["Step"]:
            header, rows = words, []
            continue
        if header is not None:
            if line.startswith("Loop time"):
                blocks.append((header, rows))
                header = None
                continue
            try:
                values = [float(w) for w in words]
            except ValueError:
                continue
            if len(values) == len(header):
                rows.append(values)
    if header is not None:
        blocks.append((header, rows))
    if not blocks:
        raise ValueError(f"{path}: no thermo output")
    names, data = blocks[block]
    table = np.array(data)
    return {name: table[:, k] for k, name in enumerate(names)}
