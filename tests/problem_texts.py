"""Problem files as text, for the tests of reading them."""

import re


def as_iso8855(text: str, names: str = r"\w+") -> str:
    """``text`` with every point ``NAME = [x, y, z]`` (NAME matching ``names``) written in ISO 8855
    axes, (-x, -y, z), and its frame declared so: the same problem in the other frame."""

    def to_iso(match):
        x, y, z = (float(v) for v in match.group(2).split(","))
        return f"{match.group(1)}[{-x}, {-y}, {z}]"

    text = re.sub(rf"^({names} = )\[([-\d.e+]+, [-\d.e+]+, [-\d.e+]+)\]", to_iso, text, flags=re.M)
    return text.replace('frame = "x_rear_y_right_z_up"', 'frame = "iso8855"')
