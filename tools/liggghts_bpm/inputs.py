"""The beam, rollers and loading of a bending run from its files: the data file read once, the bending
geometry the beam carries (explicit, its data file's bpm-geometry header lines or the generator's summary),
the rollers it places and the nominal section it gives. Neither a default span nor Table 1's geometry is
used silently: a beam without geometry and no explicit span is a MissingGeometry."""
from __future__ import annotations

import json
from pathlib import Path

from .io import read_data
from .model import Beam, Loading, Rollers
from .params import TABLE1, BeamGeometry


class MissingGeometry(ValueError):
    """A beam without its bending set-up and no explicit span."""


def beam_geometry(dat, geometry=None, summary=None, where="the beam"):
    """The bending set-up that travels with a beam: `geometry` if given, else
    the data file's bpm-geometry header lines, else the generator summary's
    bending_geometry; None if there is none."""
    if geometry is not None:
        return geometry
    if dat.get("geometry"):
        return BeamGeometry.from_dict(dat["geometry"], source="data file")
    if summary:
        s = json.loads(Path(summary).read_text())
        if s.get("bending_geometry"):
            return BeamGeometry.from_dict(s["bending_geometry"], source=str(summary))
        raise MissingGeometry(f"{summary} has no 'bending_geometry' (support span and "
                              f"roller positions): regenerate the beam with `bpm generate`, "
                              f"or give --span")
    return None


def resolve_setup(dat, span=None, geometry=None, summary=None, where="the beam"):
    """(span, centre, load offset, geometry) of a beam: an explicit span
    (rollers symmetric about the particles' extent, load points at L/4),
    else the beam's own geometry; else MissingGeometry."""
    if span is not None:
        if span <= 0:
            raise ValueError(f"span must be positive, got {span}")
        return span, None, None, None
    g = beam_geometry(dat, geometry, summary, where)
    if g is None:
        raise MissingGeometry(
            f"{where} carries no bending geometry (support span, roller positions): "
            f"its data file has no bpm-geometry header lines and no generator summary was "
            f"given; give --span (and --summary beam.json for the roller positions), or "
            f"regenerate it with `bpm generate`. Table 1's full-scale 3.6 mm span is not "
            f"used silently.")
    return g.support_span, g.center, g.load_offset, g


def beam_setup(dat, o):
    """(span, centre, load offset, roller radius) of run o."""
    span, center, load_offset, g = resolve_setup(dat, o.span, o.geometry, o.summary, o.data)
    radius = o.roller_radius or (g.roller_radius if g else TABLE1.roller_radius)
    return span, center, load_offset, radius


def nominal_of(geometry, nominal=None):
    """The beam's nominal (b, h): `nominal` when given, else width and height of its bending geometry, or
    None when it carries none."""
    if nominal:
        return tuple(float(v) for v in nominal)
    if geometry is None or not (geometry.width > 0 and geometry.height > 0):
        return None
    return (geometry.width, geometry.height)


def own_geometry(dat, o):
    """The bending geometry beam o.data carries (BendingOptions.geometry, its header lines or the summary),
    None when it carries none."""
    try:
        return beam_geometry(dat, o.geometry, o.summary, o.data)
    except MissingGeometry:
        return None


def beam_inputs(o):
    """(Beam, Rollers, Loading) of the bending run o (bending.BendingOptions): its data file read once, the
    rollers from o.span or the beam's own geometry (MissingGeometry without either)."""
    dat = read_data(o.data)
    span, center, load_offset, radius = beam_setup(dat, o)
    beam = Beam.from_data(dat, own_geometry(dat, o))
    return beam, Rollers(span, center, load_offset, radius), Loading(o.deflection, o.vload, o.steps)
