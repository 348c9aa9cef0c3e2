import numpy as np
import pytest

from microcal.colour import fit_colour, linearise


@pytest.fixture(scope="module")
def real_charts():
    """A ColorChecker through two cameras' measured sensitivities under daylight and tungsten."""
    from microcal.synth.colour import camera_chart

    return [camera_chart(cam, ill, seed=k) for k, (cam, ill) in
            enumerate([("Nikon 5100 (NPL)", "D65"), ("Canon EOS 5D Mark II", "A"), ("Sigma SDMerill (NPL)", "D65"),
                       ("Nikon 5100 (NPL)", "FL2")])]


def test_srgb8_is_the_iec_curve_and_gamma_is_the_papers():
    v = np.array([0.0, 10.0, 128.0, 255.0])
    x = v / 255
    iec = np.where(x <= 0.04045, x / 12.92, ((x + 0.055) / 1.055) ** 2.4)
    assert np.allclose(linearise(v, "srgb8"), iec) and np.allclose(linearise(v * 257, "srgb16"), iec)
    assert np.allclose(linearise(x, "srgb"), iec) and np.allclose(linearise(v, "gamma2.2-8"), x ** 2.2)
    assert abs(linearise(np.array(128.0), "srgb8") - 0.2158605) < 1e-6
    from microcal.colour import encode_as
    lin = np.linspace(-0.0, 1.0, 50)
    for enc in ("srgb8", "srgb16", "srgb", "gamma2.2-8", "linear"):
        assert np.allclose(linearise(encode_as(lin, enc), enc), lin)


def test_srgb8_decoded_by_the_srgb_curve_fits_real_charts_better_than_the_power_2_2(real_charts):
    from microcal.colour import delta_e00, encode_as

    ratios = []
    for chart in real_charts:
        m8 = np.round(encode_as(chart.measured, "srgb8"))
        r8 = np.round(encode_as(chart.reference, "srgb8"))
        de = {}
        for enc in ("srgb8", "gamma2.2-8"):
            M, R = linearise(m8, enc), linearise(r8, enc)
            C = fit_colour(M, R, "pinv").ccm
            de[enc] = float(np.mean(delta_e00(chart.reference, M @ C.T)))   # pixels decoded alike
        ratios.append(de["gamma2.2-8"] / de["srgb8"])
    assert min(ratios) > 1.03, ratios        # the issue measured 1.07-1.23x on real charts
