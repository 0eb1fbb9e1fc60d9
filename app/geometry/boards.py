"""``handsfree board --out FILE.pdf``: printable ChArUco boards and the workspace master.

A sheet is a list of shapes in [mm] on a page (origin top-left, x right, y down). The same
shapes are written to PDF (vector, true size) and can be rasterised with OpenCV, which is
how the tests check that what is printed is what the detector expects.
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np

from app.errors import ConfigError, HandsFreeError, choices_message
from app.geometry.board import Board
from app.geometry.master import WorkspaceMaster

PAPER_SIZES_MM = {"A4": (210.0, 297.0), "A3": (297.0, 420.0), "letter": (215.9, 279.4)}
DEFAULT_BOARD = "charuco:5x7:35mm:26mm:DICT_5X5_100"
SCALE_BAR_MM = 100.0


@dataclass(frozen=True)
class Rect:
    """A filled black rectangle; x, y (top-left), w, h in [mm]."""

    x: float
    y: float
    w: float
    h: float


@dataclass(frozen=True)
class Line:
    """A black line from (x0, y0) to (x1, y1), width in [mm]."""

    x0: float
    y0: float
    x1: float
    y1: float
    width: float = 0.3


@dataclass(frozen=True)
class Text:
    """Text whose baseline starts at (x, y), height ``size`` in [mm]."""

    x: float
    y: float
    text: str
    size: float = 3.5


@dataclass
class Sheet:
    """One page: its size (width, height) in [mm] and the shapes on it."""

    width_mm: float
    height_mm: float
    title: str
    shapes: list = field(default_factory=list)


def charuco_sheet(board: Board, paper: str = "A4") -> Sheet:
    """A ChArUco board centred on a sheet, with its dimensions and a 100 mm scale bar."""
    if board.kind != "charuco":
        raise ConfigError("printable boards are ChArUco (a plain chessboard has no markers to "
                          "fix its origin); e.g. " + DEFAULT_BOARD)
    pw, ph = _paper(paper)
    bw, bh = board.cols * board.square_m * 1e3, board.rows * board.square_m * 1e3
    def fits(w: float, h: float) -> bool:
        return bw <= w - 20 and bh <= h - 40   # room for the label and the scale bar

    if not fits(pw, ph) and fits(ph, pw):
        pw, ph = ph, pw  # landscape
    if not fits(pw, ph):
        raise ConfigError(f"a {bw:.0f} × {bh:.0f} mm board does not fit on {paper} with room "
                          "for its label; choose a larger paper ("
                          + ", ".join(PAPER_SIZES_MM) + ") or smaller squares")
    x0, y0 = (pw - bw) / 2, (ph - bh) / 2
    sheet = Sheet(pw, ph, f"ChArUco {board.cols}×{board.rows}")
    sq = board.square_m * 1e3
    cv_board = board.cv_charuco_board()
    marker_corners = np.asarray(cv_board.getObjPoints(), dtype=np.float64).reshape(-1, 4, 3) * 1e3
    cells = {}
    for mid, corners in zip(np.asarray(cv_board.getIds()).ravel(), marker_corners):
        centre = corners[:, :2].mean(axis=0)
        cells[(int(centre[0] // sq), int(centre[1] // sq))] = (int(mid), corners[0, :2])
    dictionary = board.aruco_dictionary()
    for j in range(board.rows):
        for i in range(board.cols):
            if (i, j) in cells:
                mid, top_left = cells[(i, j)]
                sheet.shapes += _marker(dictionary, mid, x0 + top_left[0], y0 + top_left[1],
                                        board.marker_m * 1e3)
            else:
                sheet.shapes.append(Rect(x0 + i * sq, y0 + j * sq, sq, sq))
    label_y = y0 + bh + 8
    sheet.shapes += [
        Text(x0, y0 - 6, f"ChArUco board {board.cols} × {board.rows} squares — square "
                         f"{sq:.1f} mm, marker {board.marker_m * 1e3:.1f} mm, {board.dictionary}"),
        Text(x0, label_y, f"board {bw:.1f} × {bh:.1f} mm; spec {board.spec}", 3.0),
        Text(x0, label_y + 5, "print at 100 % (no 'fit to page'); the bar below must measure "
                              f"{SCALE_BAR_MM:.0f} mm", 3.0),
    ]
    sheet.shapes += _scale_bar(x0, label_y + 10)
    return sheet


def master_sheet(master: WorkspaceMaster, margin_mm: float = 60.0) -> Sheet:
    """The workspace master at true size on a page just large enough for it.

    Each marker is centred on its point, with a cross-hair at the exact centre, its name and
    its coordinates in [mm]; the x and y axes and the overall dimensions are drawn too.
    """
    x_min, y_min, x_max, y_max = (v * 1e3 for v in master.extent_m())
    pw = x_max - x_min + 2 * margin_mm
    ph = y_max - y_min + 2 * margin_mm
    # page position (y down the page) of H's origin; H's y runs up the page
    ox, oy = margin_mm - x_min, margin_mm + y_max
    sheet = Sheet(pw, ph, "workspace master")
    dictionary = master.aruco_dictionary()
    m = master.marker_m * 1e3
    for k, (point, mid) in enumerate(zip(master.points_m * 1e3, master.ids)):
        cx, cy = ox + point[0], oy - point[1]
        sheet.shapes += _marker(dictionary, int(mid), cx - m / 2, cy - m / 2, m)
        arm = m / 2 + 4
        inner = m / 2 + 1
        sheet.shapes += [Line(cx - arm, cy, cx - inner, cy), Line(cx + inner, cy, cx + arm, cy),
                         Line(cx, cy - arm, cx, cy - inner), Line(cx, cy + inner, cx, cy + arm),
                         Text(cx - m / 2, cy + m / 2 + 8, f"P{k} (id {mid})", 3.0),
                         Text(cx - m / 2, cy + m / 2 + 12, f"x {point[0]:.1f}, y {point[1]:.1f} mm",
                              2.5)]
    # axes from the origin (x right, y up the page), and the overall dimensions
    sheet.shapes += [Line(ox, oy + m, ox + 60, oy + m, 0.5), Text(ox + 62, oy + m + 1, "x", 4),
                     Line(ox - m, oy, ox - m, oy - 60, 0.5), Text(ox - m - 1.5, oy - 63, "y", 4)]
    w, h = x_max - x_min, y_max - y_min
    top, bottom = oy - y_max, oy - y_min
    dim_y = top - m / 2 - 14
    sheet.shapes += [Line(ox + x_min, dim_y, ox + x_max, dim_y),
                     Line(ox + x_min, dim_y - 3, ox + x_min, dim_y + 3),
                     Line(ox + x_max, dim_y - 3, ox + x_max, dim_y + 3),
                     Text(ox + x_min + w / 2 - 12, dim_y - 2, f"{w:.1f} mm", 3.5)]
    dim_x = ox + x_max + m / 2 + 8
    sheet.shapes += [Line(dim_x, top, dim_x, bottom),
                     Line(dim_x - 3, top, dim_x + 3, top),
                     Line(dim_x - 3, bottom, dim_x + 3, bottom),
                     Text(dim_x + 4, top + h / 2, f"{h:.1f} mm", 3.5)]
    sheet.shapes += [
        Text(8, 10, f"Hands-Free workspace master: {len(master.ids)} markers "
                    f"{m:.1f} mm ({master.dictionary}); origin at P0 (bottom left), x right, "
                    f"y up; sheet {pw:.0f} × {ph:.0f} mm", 4.0),
        Text(8, 16, "print at 100 % (no 'fit to page'); the bar must measure "
                    f"{SCALE_BAR_MM:.0f} mm", 3.0),
    ]
    sheet.shapes += _scale_bar(8, ph - 8)
    return sheet


def rasterize(sheet: Sheet, px_per_mm: float) -> np.ndarray:
    """(H, W) uint8 image of the sheet's rectangles (white paper, black ink); lines and text
    are left out, they carry no geometry the detector uses."""
    h, w = int(round(sheet.height_mm * px_per_mm)), int(round(sheet.width_mm * px_per_mm))
    image = np.full((h, w), 255, np.uint8)
    for s in sheet.shapes:
        if isinstance(s, Rect):
            x0, y0 = int(round(s.x * px_per_mm)), int(round(s.y * px_per_mm))
            x1, y1 = int(round((s.x + s.w) * px_per_mm)), int(round((s.y + s.h) * px_per_mm))
            image[y0:y1, x0:x1] = 0
    return image


def write_pdf(sheets: list[Sheet], path: str | Path) -> Path:
    """Write the sheets as pages of one PDF at true size (1 mm = 72 / 25.4 pt)."""
    from reportlab.lib.units import mm
    from reportlab.pdfgen import canvas

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    c = canvas.Canvas(str(path), pagesize=(sheets[0].width_mm * mm, sheets[0].height_mm * mm),
                      pageCompression=0, invariant=1)
    c.setTitle("Hands-Free calibration boards")
    for sheet in sheets:
        c.setPageSize((sheet.width_mm * mm, sheet.height_mm * mm))
        ph = sheet.height_mm
        c.setFillColorRGB(0, 0, 0)
        c.setStrokeColorRGB(0, 0, 0)
        for s in sheet.shapes:
            if isinstance(s, Rect):
                c.rect(s.x * mm, (ph - s.y - s.h) * mm, s.w * mm, s.h * mm, stroke=0, fill=1)
            elif isinstance(s, Line):
                c.setLineWidth(s.width * mm)
                c.line(s.x0 * mm, (ph - s.y0) * mm, s.x1 * mm, (ph - s.y1) * mm)
            elif isinstance(s, Text):
                c.setFont("Helvetica", s.size * mm / 0.72)
                c.drawString(s.x * mm, (ph - s.y) * mm, s.text)
        c.showPage()
    c.save()
    return path


def _marker(dictionary, marker_id: int, x: float, y: float, side: float) -> list[Rect]:
    """The black cells of one ArUco marker (with its 1-cell border), runs merged per row."""
    bits = dictionary.markerSize + 2
    img = cv2.aruco.generateImageMarker(dictionary, marker_id, bits)
    cell = side / bits
    rects = []
    for r in range(bits):
        c = 0
        while c < bits:
            if img[r, c] < 128:
                start = c
                while c < bits and img[r, c] < 128:
                    c += 1
                rects.append(Rect(x + start * cell, y + r * cell, (c - start) * cell, cell))
            else:
                c += 1
    return rects


def _scale_bar(x: float, y: float) -> list:
    shapes: list[Rect | Line | Text] = [Rect(x + i * 10.0, y, 10.0, 2.0) for i in range(0, 10, 2)]
    shapes += [Line(x, y + 2, x + SCALE_BAR_MM, y + 2, 0.2), Line(x, y - 1, x, y + 3, 0.2),
               Line(x + SCALE_BAR_MM, y - 1, x + SCALE_BAR_MM, y + 3, 0.2),
               Text(x + SCALE_BAR_MM + 3, y + 2, f"{SCALE_BAR_MM:.0f} mm", 3.0)]
    return shapes


def _paper(name: str) -> tuple[float, float]:
    if name not in PAPER_SIZES_MM:
        raise ConfigError(choices_message("paper size", name, PAPER_SIZES_MM))
    return PAPER_SIZES_MM[name]


def board_argument(text: str) -> Board:
    """argparse ``type=`` for a board spec, keeping :meth:`Board.parse`'s message."""
    try:
        return Board.parse(text)
    except HandsFreeError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def cli(argv: list[str]) -> int:
    """Entry point of ``handsfree board``."""
    p = argparse.ArgumentParser(prog="handsfree board",
                                description="Write printable ChArUco boards and the workspace "
                                            "master (true size, dimensions printed) to a PDF.")
    p.add_argument("--out", type=Path, required=True, help="PDF file to write")
    p.add_argument("--board", type=board_argument, action="append",
                   help=f"ChArUco board spec, repeatable (default {DEFAULT_BOARD})")
    p.add_argument("--paper", default="A4", choices=list(PAPER_SIZES_MM))
    p.add_argument("--no-master", action="store_true", help="leave out the workspace master")
    p.add_argument("--master-marker", default="40mm",
                   help="side of the master's markers (default 40mm)")
    args = p.parse_args(argv)
    from app.geometry.board import parse_length_m

    boards = args.board or [Board.parse(DEFAULT_BOARD)]
    sheets = [charuco_sheet(b, args.paper) for b in boards]
    if not args.no_master:
        sheets.append(master_sheet(WorkspaceMaster.paper(parse_length_m(args.master_marker))))
    write_pdf(sheets, args.out)
    for s in sheets:
        print(f"{s.title}: page {s.width_mm:.0f} × {s.height_mm:.0f} mm")
    print(f"wrote {args.out} ({len(sheets)} pages); print at 100 % scale")
    return 0
