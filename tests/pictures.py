"""What the tests ask of a picture or a movie frame: that something is drawn on it."""
from pathlib import Path

import imageio.v3 as iio
import numpy as np


def not_blank(picture) -> bool:
    """A picture (pixels, or the path of a PNG) shows something: its RGB varies (std > 20 of 255) over more than
    20 distinct colours, which a blank or single-colour canvas with a title does not."""
    pixels = iio.imread(picture) if isinstance(picture, (str, Path)) else np.asarray(picture)
    pixels = pixels[..., :3]
    return bool(pixels.std() > 20 and len(np.unique(pixels.reshape(-1, 3), axis=0)) > 20)
