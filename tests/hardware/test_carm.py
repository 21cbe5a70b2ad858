"""The C-arm backends: a recorded video through the frame grabber, a DICOM folder via pydicom."""

from __future__ import annotations

import threading

import cv2
import numpy as np
import pytest

from hardware.carm import DicomFolderImager, VideoXrayImager
from hardware.interface import DeviceError, XrayImager


def test_video_frame_grabber(tmp_path):
    rng = np.random.default_rng(3)
    frames = [rng.integers(0, 256, (40, 40), dtype=np.uint8) for _ in range(2)]
    frames[0][:5, :5] = 255  # a saturated corner stays saturated
    path = tmp_path / "fluoro.avi"
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"FFV1"), 25.0, (40, 40), False)
    for frame in frames:
        writer.write(frame)
    writer.release()
    with VideoXrayImager(path) as imager:
        assert isinstance(imager, XrayImager)
        shot = imager.acquire()
        assert shot.image.dtype == np.uint16 and shot.image.shape == (40, 40)
        np.testing.assert_array_equal(shot.image, frames[0].astype(np.uint16) * 257)
        assert shot.image[0, 0] == 65535 and shot.source == f"video:{path}"
        inverted = VideoXrayImager(path, invert=True).acquire()
        np.testing.assert_array_equal(inverted.image, 65535 - shot.image)
        imager.acquire()
        with pytest.raises(DeviceError, match="no frame"):
            imager.acquire()


@pytest.fixture
def dicom():
    """pydicom (a dependency: every run writes its shots as DICOM)."""
    import pydicom

    return pydicom


def write_dicom(path, pixels, *, instance, photometric="MONOCHROME2", bits=12, kvp=70.0):
    from pydicom.dataset import Dataset, FileMetaDataset
    from pydicom.uid import ExplicitVRLittleEndian, generate_uid

    meta = FileMetaDataset()
    meta.MediaStorageSOPClassUID = "1.2.840.10008.5.1.4.1.1.12.1"  # X-ray angiographic image
    meta.MediaStorageSOPInstanceUID = generate_uid()
    meta.TransferSyntaxUID = ExplicitVRLittleEndian
    ds = Dataset()
    ds.file_meta = meta
    ds.SOPClassUID = meta.MediaStorageSOPClassUID
    ds.SOPInstanceUID = meta.MediaStorageSOPInstanceUID
    ds.Modality = "XA"
    ds.InstanceNumber = instance
    ds.KVP = kvp
    ds.XRayTubeCurrent = 4
    ds.ExposureTime = 100
    ds.DistanceSourceToDetector = 1000.0
    frames = pixels if pixels.ndim == 3 else pixels[np.newaxis]
    if pixels.ndim == 3:
        ds.NumberOfFrames = len(frames)
    ds.Rows, ds.Columns = frames.shape[1:]
    ds.SamplesPerPixel = 1
    ds.PhotometricInterpretation = photometric
    ds.BitsAllocated, ds.BitsStored, ds.HighBit = 16, bits, bits - 1
    ds.PixelRepresentation = 0
    ds.PixelData = pixels.astype("<u2").tobytes()
    ds.save_as(path, enforce_file_format=True)


def to16(values):
    return np.round(values * (65535 / 4095)).astype(np.uint16)


def test_dicom_folder(tmp_path, dicom):
    rng = np.random.default_rng(4)
    a = rng.integers(0, 4096, (16, 20), dtype=np.uint16)
    b = rng.integers(0, 4096, (16, 20), dtype=np.uint16)
    cine = rng.integers(0, 4096, (2, 16, 20), dtype=np.uint16)
    write_dicom(tmp_path / "z_first.dcm", a, instance=1)  # InstanceNumber beats the file name
    write_dicom(tmp_path / "a_second.dcm", b, instance=2, photometric="MONOCHROME1", kvp=75.0)
    write_dicom(tmp_path / "m_cine.dcm", cine, instance=3)
    (tmp_path / "notes.txt").write_text("not DICOM")

    imager = DicomFolderImager(tmp_path)
    assert isinstance(imager, XrayImager)
    first = imager.acquire()
    assert first.image.dtype == np.uint16 and first.image.shape == (16, 20)
    np.testing.assert_array_equal(first.image, to16(a))
    assert first.source == "dicom:z_first.dcm"
    assert first.exposure == {
        "kvp": 70.0,
        "ma": 4.0,
        "exposure_time_ms": 100.0,
        "sid_mm": 1000.0,
    }
    second = imager.acquire()  # MONOCHROME1: flipped so that bright is high
    np.testing.assert_array_equal(second.image, 65535 - to16(b))
    assert second.exposure["kvp"] == 75.0
    cine_shots = [imager.acquire(), imager.acquire()]
    assert [s.source for s in cine_shots] == ["dicom:m_cine.dcm#0", "dicom:m_cine.dcm#1"]
    np.testing.assert_array_equal(cine_shots[1].image, to16(cine[1]))
    with pytest.raises(DeviceError, match="no new DICOM shot"):
        imager.acquire()


def test_a_file_that_is_not_dicom_is_skipped_once_and_said(tmp_path, dicom, caplog):
    """A corrupt .dcm (its preamble and prefix overwritten) and a note beside the shots: each
    skipped with a warning naming it, once (not re-read on every scan), and listed in
    ``skipped``; the good shot still comes."""
    good = np.full((8, 8), 1000, np.uint16)
    write_dicom(tmp_path / "good.dcm", good, instance=1)
    write_dicom(tmp_path / "broken.dcm", good, instance=2)
    data = (tmp_path / "broken.dcm").read_bytes()
    (tmp_path / "broken.dcm").write_bytes(b"\xff" * 200 + data[200:])
    (tmp_path / "notes.txt").write_text("not DICOM")
    imager = DicomFolderImager(tmp_path)
    with caplog.at_level("WARNING", logger="hardware.carm"):
        np.testing.assert_array_equal(imager.acquire().image, to16(good))
        with pytest.raises(DeviceError, match="no new DICOM shot"):
            imager.acquire()
    assert sorted(name for name, _ in imager.skipped) == ["broken.dcm", "notes.txt"]
    warned = [r.getMessage() for r in caplog.records]
    assert (
        sum("broken.dcm" in m for m in warned) == 1 and sum("notes.txt" in m for m in warned) == 1
    )
    write_dicom(tmp_path / "broken.dcm", good, instance=2)  # the copy completes: read after all
    np.testing.assert_array_equal(imager.acquire().image, to16(good))


def test_dicom_folder_waits_for_a_new_shot(tmp_path, dicom):
    imager = DicomFolderImager(tmp_path, wait_s=2.0, poll_s=0.01)
    image = np.full((8, 8), 1000, np.uint16)
    timer = threading.Timer(0.1, write_dicom, (tmp_path / "late.dcm", image), {"instance": 1})
    timer.start()
    shot = imager.acquire()
    timer.join()
    np.testing.assert_array_equal(shot.image, to16(image))


def test_dicom_folder_errors(tmp_path, dicom):
    with pytest.raises(DeviceError, match="not a folder"):
        DicomFolderImager(tmp_path / "missing")
    with pytest.raises(DeviceError, match=r"within 0\.05 s"):
        DicomFolderImager(tmp_path, wait_s=0.05, poll_s=0.01).acquire()
