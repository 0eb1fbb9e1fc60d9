"""The calibration wizard in the page: four steps (camera, plane H, robot W → R, save) over
the headless :class:`app.geometry.calibration_session.CalibrationSession`."""

from app.ui.wizard.calibration_wizard import CalibrationWizard

__all__ = ["CalibrationWizard"]
