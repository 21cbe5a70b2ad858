"""``distalnav run``'s device flags with recorded files in place of the devices."""

from dataclasses import replace

import cv2
import numpy as np
import pytest

from models.scenario import load_scenario
from sim.procedure.trial import run_trial

BASE = load_scenario()
FAST = replace(BASE, errors=replace(BASE.errors, calibration=False))


def _dicom_shot(path, pixels):
    pydicom = pytest.importorskip("pydicom")
    from pydicom.dataset import Dataset, FileMetaDataset
    from pydicom.uid import ExplicitVRLittleEndian, generate_uid

    meta = FileMetaDataset()
    meta.MediaStorageSOPClassUID = "1.2.840.10008.5.1.4.1.1.12.1"
    meta.MediaStorageSOPInstanceUID = generate_uid()
    meta.TransferSyntaxUID = ExplicitVRLittleEndian
    ds = Dataset()
    ds.file_meta, ds.Modality, ds.InstanceNumber = meta, "XA", 1
    ds.SOPClassUID, ds.SOPInstanceUID = meta.MediaStorageSOPClassUID, generate_uid()
    ds.Rows, ds.Columns = pixels.shape
    ds.SamplesPerPixel, ds.PhotometricInterpretation = 1, "MONOCHROME2"
    ds.BitsAllocated, ds.BitsStored, ds.HighBit, ds.PixelRepresentation = 16, 16, 15, 0
    ds.PixelData = pixels.astype("<u2").tobytes()
    ds.save_as(path, enforce_file_format=True)
    return pydicom


def test_a_dicom_shot_of_another_size_is_refused_with_the_sizes(tmp_path):
    _dicom_shot(tmp_path / "shot1.dcm", np.full((64, 64), 30000, np.uint16))
    report = run_trial(FAST, "frontoparallel", carm=f"dicom:{tmp_path}").report
    assert report["status"] == "refused"
    assert "64x64 px" in report["refusal_reason"] and "1024x1024" in report["refusal_reason"]


def test_a_camera_that_sees_no_marker_never_images(tmp_path):
    path = tmp_path / "dark.avi"
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"FFV1"), 20.0, (256, 96), False)
    for _ in range(5):
        writer.write(np.zeros((96, 256), np.uint8))
    writer.release()
    result = run_trial(FAST, "oracle", tracker=f"camera:{path}")
    assert result.report["status"] == "refused"
    assert "no shot could be taken" in result.report["refusal_reason"]
    assert result.report["fluoro_shots"] == 0
    assert not any(cmd == ("laser", (True,)) for cmd in result.twin.robot.commands)


@pytest.mark.parametrize(("flag", "value"), [("tracker", "usb:0"), ("carm", "film:1")])
def test_an_unknown_device_spec_names_the_flag(flag, value):
    with pytest.raises(ValueError, match=f"--{flag}"):
        run_trial(FAST, "oracle", **{flag: value})
