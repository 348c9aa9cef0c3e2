"""microcal.synth.colour: synthetic and camera-simulated colour charts."""


def test_colour_science_leaves_numpys_print_options_alone():
    """Importing colour-science sets numpy's legacy 1.13 printing for the whole process (12 digits in
    str(float64), hence in CSVs pandas writes later): seen as a study's fits.csv losing digits after a
    colour test ran in the same pytest worker."""
    import subprocess
    import sys

    code = ("import numpy as np; from microcal.synth.colour import colour_science; colour_science(); "
            "print(np.get_printoptions()['legacy'], str(np.float64(1) / 3))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split()
    assert out == ["False", str(1 / 3)]
