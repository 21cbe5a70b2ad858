"""A fluoroscopic shot as a DICOM file: its technique and acquisition geometry as header tags.

One table maps the keys of ``XrayShot.exposure`` to the DICOM attributes of the X-Ray
Radiofluoroscopic (XRF) image (PS3.3 A.16: the X-Ray Acquisition, XA/XRF Positioner and X-Ray
Image modules) with each key's unit.  :func:`exposure_from_dataset` reads them from a header
(``hardware.carm.DicomFolderImager``); :func:`write_shot` writes a shot as a single-frame XRF
image, 16 bits stored, MONOCHROME2 (bright where more radiation reached the detector), so that the
folder reads back bit for bit through ``--carm dicom:DIR`` and opens in any DICOM viewer.

Keys (``XrayShot.exposure``): ``kvp`` (kV), ``ma`` (mA), ``exposure_time_ms`` (ms), ``mas``
(mAs), ``sid_mm`` and ``sod_mm`` (source to detector and to isocentre, mm),
``primary_angle_deg`` and ``secondary_angle_deg`` (the positioner's angles, deg),
``pixel_spacing_mm`` (at the detector, mm), ``dap_dgy_cm2`` (dose-area product, dGy cm^2).

Needs pydicom.
"""

from __future__ import annotations

import datetime
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from hardware.interface import XrayShot

__all__ = [
    "TAGS",
    "DicomTag",
    "Series",
    "exposure_from_dataset",
    "new_series",
    "write_shot",
    "write_shots",
]

XRF_IMAGE_STORAGE = "1.2.840.10008.5.1.4.1.1.12.2"


@dataclass(frozen=True)
class DicomTag:
    """One exposure key's DICOM attribute: ``keyword`` (pydicom's), the factor from the tag's
    unit to the key's, and its value representation: ``DS`` (decimal string), ``IS`` (integer
    string: written rounded) or ``FL`` (binary float)."""

    keyword: str
    factor: float = 1.0
    vr: str = "DS"


# exposure key -> the attributes that carry it, the preferred (written) one first
TAGS: dict[str, tuple[DicomTag, ...]] = {
    "kvp": (DicomTag("KVP"),),  # (0018,0060) kV
    "ma": (DicomTag("XRayTubeCurrent", vr="IS"),),  # (0018,1151) mA
    "exposure_time_ms": (DicomTag("ExposureTime", vr="IS"),),  # (0018,1150) ms
    # (0018,1153) uAs, else (0018,1152) mAs
    "mas": (DicomTag("ExposureInuAs", 1e-3, vr="IS"), DicomTag("Exposure", vr="IS")),
    "sid_mm": (DicomTag("DistanceSourceToDetector"),),  # (0018,1110) mm
    "sod_mm": (DicomTag("DistanceSourceToIsocenter", vr="FL"),),  # (0018,9402) mm
    "primary_angle_deg": (DicomTag("PositionerPrimaryAngle"),),  # (0018,1510) deg
    "secondary_angle_deg": (DicomTag("PositionerSecondaryAngle"),),  # (0018,1511) deg
    # (0018,115E) dGy cm^2 (PS3.3 C.8.7.2.1: the area dose product of the image)
    "dap_dgy_cm2": (DicomTag("ImageAndFluoroscopyAreaDoseProduct"),),
}


def exposure_from_dataset(ds: Any) -> dict[str, float]:
    """The exposure keys a DICOM header carries (the first attribute present of each), in the
    keys' units; ``pixel_spacing_mm`` from ImagerPixelSpacing (0018,1164) where it is square."""
    out: dict[str, float] = {}
    for key, tags in TAGS.items():
        for tag in tags:
            value = _number(getattr(ds, tag.keyword, None))
            if value is not None:
                out[key] = value * tag.factor
                break
    spacing = getattr(ds, "ImagerPixelSpacing", None)
    try:
        rows, cols = (float(v) for v in spacing)  # type: ignore[union-attr]
    except (TypeError, ValueError):
        rows = cols = float("nan")
    if rows == cols:
        out["pixel_spacing_mm"] = rows
    return out


def _number(value: Any) -> float | None:
    if value is None or value == "":
        return None
    try:
        return float(value)
    except (TypeError, ValueError):
        return None


@dataclass(frozen=True)
class Series:
    """What the shots of one run share: their study and series (UIDs made once per run)."""

    study_uid: str
    series_uid: str
    description: str
    when: datetime.datetime


def new_series(description: str) -> Series:
    """A new study and series for a run's shots, stamped now (UTC)."""
    from pydicom.uid import generate_uid

    now = datetime.datetime.now(datetime.UTC)
    return Series(generate_uid(), generate_uid(), description[:64], now)


def write_shot(path: str | Path, shot: XrayShot, series: Series, instance: int) -> Path:
    """Write ``shot`` as ``path`` (an XRF image, instance number ``instance`` of ``series``).

    The image must be (H, W) uint16; its exposure keys of :data:`TAGS` (and
    ``pixel_spacing_mm``) go into their attributes; keys with no DICOM attribute (the twin's
    ``photons_per_pixel``) are left out.  Raises ValueError for an image of another type or shape.
    """
    from pydicom.dataset import Dataset, FileMetaDataset
    from pydicom.uid import ExplicitVRLittleEndian, generate_uid

    image = shot.image
    if image.dtype != np.uint16 or image.ndim != 2:
        raise ValueError(f"a shot is (H, W) uint16, got {image.dtype} {image.shape}")
    meta = FileMetaDataset()
    meta.MediaStorageSOPClassUID = XRF_IMAGE_STORAGE
    meta.MediaStorageSOPInstanceUID = generate_uid()
    meta.TransferSyntaxUID = ExplicitVRLittleEndian
    ds = Dataset()
    ds.file_meta = meta
    _identify(ds, meta.MediaStorageSOPInstanceUID, series, instance, shot.source)
    _technique(ds, shot.exposure)
    ds.Rows, ds.Columns = image.shape
    ds.SamplesPerPixel = 1
    ds.PhotometricInterpretation = "MONOCHROME2"
    ds.BitsAllocated, ds.BitsStored, ds.HighBit = 16, 16, 15
    ds.PixelRepresentation = 0
    ds.PixelData = image.astype("<u2").tobytes()
    path = Path(path)
    ds.save_as(path, enforce_file_format=True)
    return path


def _identify(ds: Any, sop_uid: str, series: Series, instance: int, source: str) -> None:
    """Patient, study, series and instance: a phantom, one study and series per run."""
    ds.SOPClassUID = XRF_IMAGE_STORAGE
    ds.SOPInstanceUID = sop_uid
    ds.Modality = "RF"
    ds.ImageType = ["ORIGINAL", "PRIMARY", "SINGLE PLANE"]
    ds.PatientName = "Phantom^Femur"
    ds.PatientID = "distalnav-phantom"
    ds.StudyInstanceUID, ds.SeriesInstanceUID = series.study_uid, series.series_uid
    ds.StudyDate = ds.SeriesDate = ds.ContentDate = series.when.strftime("%Y%m%d")
    ds.StudyTime = ds.SeriesTime = ds.ContentTime = series.when.strftime("%H%M%S")
    ds.SeriesDescription = series.description
    ds.SeriesNumber = 1
    ds.InstanceNumber = instance
    ds.Manufacturer = "distalnav"
    ds.ImageComments = f"source: {source}"[:10240]


def _technique(ds: Any, exposure: Mapping[str, float]) -> None:
    for key, (tag, *_) in TAGS.items():
        if key in exposure:
            value = float(exposure[key]) / tag.factor
            setattr(ds, tag.keyword, _value(value, tag.vr))
    if "pixel_spacing_mm" in exposure:
        spacing = _ds(float(exposure["pixel_spacing_mm"]))
        ds.ImagerPixelSpacing = [spacing, spacing]


def _value(value: float, vr: str) -> float | str:
    if vr == "FL":
        return value
    return str(round(value)) if vr == "IS" else _ds(value)


def _ds(value: float) -> str:
    """A decimal string (DS) of at most 16 characters that reads back as close as DS allows."""
    text = repr(value)
    return text if len(text) <= 16 else f"{value:.10g}"


def write_shots(shots: Sequence[XrayShot], folder: str | Path, description: str) -> list[Path]:
    """Every shot of a run as ``folder/shot_NNN.dcm`` (one new series, instance numbers in the
    order taken); an earlier run's ``shot_*.dcm`` there are removed first."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    for stale in folder.glob("shot_*.dcm"):
        stale.unlink()
    series = new_series(description)
    return [
        write_shot(folder / f"shot_{i:03d}.dcm", shot, series, i)
        for i, shot in enumerate(shots, start=1)
    ]
