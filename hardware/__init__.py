"""The one hardware interface (protocols and records) and the real drivers.

Imports ``models`` only.  The sim backends in ``sim/`` implement the same interface.

- ``interface``: the protocols and records every backend implements;
- ``protocol``: the robot's serial protocol codec (``docs/serial-protocol.md``), no I/O;
- ``serial_robot``: the robot driver on pyserial (``SerialRobot``);
- ``emulator``: the robot firmware emulator and ``distalnav emulate-robot`` (``emulator.cli.main``);
- ``camera``: the stereo camera over OpenCV capture (``VideoStereoCamera``);
- ``carm``: the C-arm over a frame grabber (``VideoXrayImager``) or a DICOM folder
  (``DicomFolderImager``); ``dicom_shot``: a shot as a DICOM file, its technique and geometry;
- ``ndi_tracker``: an NDI tracker through scikit-surgerynditracker (``NdiTracker``, the ``ndi``
  extra); ``igtl``: an OpenIGTLink server (``IgtlServer``, pyigtl);
- ``devices``: opening each real device from its command-line spec (``open_carm``,
  ``open_tracker``, ``open_robot``);
- ``console``: the operator at the console (``ConsoleOperator``) for the bench's acquisitions;
- ``clock``: the real session clock (``MonotonicClock``); ``video``: OpenCV capture helpers.
"""
