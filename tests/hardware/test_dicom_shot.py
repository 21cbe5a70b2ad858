"""A shot written as DICOM reads back bit for bit, with its technique and geometry."""

from __future__ import annotations

import numpy as np
import pydicom
import pytest

from hardware.carm import DicomFolderImager
from hardware.dicom_shot import TAGS, exposure_from_dataset, write_shot, write_shots
from hardware.interface import XrayShot

EXPOSURE = {
    "kvp": 70.0,
    "ma": 3.0,
    "exposure_time_ms": 40.0,
    "mas": 0.12,
    "sid_mm": 1000.0,
    "sod_mm": 600.0,
    "primary_angle_deg": -87.25,
    "secondary_angle_deg": 1.5,
    "pixel_spacing_mm": 0.2255859375,
    "dap_dgy_cm2": 0.031,
}


def _shot(rng, shape=(48, 64), exposure=EXPOSURE) -> XrayShot:
    image = rng.integers(0, 65536, shape, dtype=np.uint16)
    image[0, :2] = (0, 65535)  # both ends of the range
    return XrayShot(image=image, timestamp_s=1.5, exposure=exposure, source="sim")


def test_shots_read_back_bit_exact_in_order_with_their_exposure(tmp_path):
    rng = np.random.default_rng(7)
    shots = [_shot(rng), _shot(rng, exposure={"photons_per_pixel": 5000.0, "sid_mm": 980.0})]
    (tmp_path / "shot_009.dcm").write_bytes(b"an earlier run's shot")
    paths = write_shots(shots, tmp_path, "distalnav run test")
    assert [p.name for p in paths] == ["shot_001.dcm", "shot_002.dcm"]
    assert not (tmp_path / "shot_009.dcm").exists()
    imager = DicomFolderImager(tmp_path)
    first, second = imager.acquire(), imager.acquire()
    np.testing.assert_array_equal(first.image, shots[0].image)
    np.testing.assert_array_equal(second.image, shots[1].image)
    assert first.image.dtype == np.uint16
    assert first.exposure == pytest.approx(EXPOSURE, rel=1e-12)
    assert second.exposure == {"sid_mm": 980.0}  # the twin's photons per pixel is no DICOM tag


def test_the_file_is_an_xrf_image_of_one_series(tmp_path):
    rng = np.random.default_rng(8)
    paths = write_shots([_shot(rng), _shot(rng)], tmp_path, "distalnav run default")
    a, b = (pydicom.dcmread(p) for p in paths)
    assert a.SOPClassUID == "1.2.840.10008.5.1.4.1.1.12.2" and a.Modality == "RF"
    assert a.StudyInstanceUID == b.StudyInstanceUID and a.SeriesInstanceUID == b.SeriesInstanceUID
    assert a.SOPInstanceUID != b.SOPInstanceUID and (a.InstanceNumber, b.InstanceNumber) == (1, 2)
    assert a.PhotometricInterpretation == "MONOCHROME2" and a.BitsStored == 16
    assert float(a.DistanceSourceToDetector) == 1000.0 and a.DistanceSourceToIsocenter == 600.0
    assert float(a.PositionerPrimaryAngle) == -87.25
    assert [float(v) for v in a.ImagerPixelSpacing] == [0.2255859375] * 2
    assert a.ExposureInuAs == 120 and a.XRayTubeCurrent == 3  # integer strings
    assert exposure_from_dataset(a) == pytest.approx(EXPOSURE, rel=1e-12)


def test_every_key_has_its_attribute_in_pydicom_s_dictionary():
    from pydicom.datadict import dictionary_VR, tag_for_keyword

    for key, tags in TAGS.items():
        for tag in tags:
            assert tag_for_keyword(tag.keyword) is not None, (key, tag.keyword)
            assert dictionary_VR(tag_for_keyword(tag.keyword)) == tag.vr, (key, tag.keyword)


@pytest.mark.parametrize("image", [np.zeros((4, 4), np.float32), np.zeros((2, 4, 4), np.uint16)])
def test_an_image_that_is_not_one_uint16_frame_is_refused(tmp_path, image):
    from hardware.dicom_shot import new_series

    shot = XrayShot(image=image, timestamp_s=0.0)
    with pytest.raises(ValueError, match="uint16"):
        write_shot(tmp_path / "x.dcm", shot, new_series("x"), 1)
    assert not (tmp_path / "x.dcm").exists()
