"""City styles: which districts a city has and what its materials look like.

A style is the "appearance domain" of a synthetic world. The default target world uses
``riverton``; pre-training uses ``ashford``, a different city (other roof colours, greener
vegetation, darker asphalt, no forests or construction sites), so that the pre-trained network meets a
real domain gap, as Cityscapes -> Potsdam does in the paper.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from ippal.world.synthetic.materials import Material as M

Palette = tuple[tuple[tuple[float, float, float], float], ...]
"""Colour options of a material: ((r, g, b), weight) pairs, sampled once per object."""


@dataclass(frozen=True)
class DistrictMix:
    """Share of the world's area taken by a district type and the relative size of one district."""

    share: float
    size: float = 1.0


@dataclass(frozen=True)
class Style:
    name: str
    districts: dict[str, DistrictMix]
    palettes: dict[M, Palette]
    district_palettes: dict[str, dict[M, Palette]] = field(default_factory=dict)
    """Per district type, palettes that replace the city-wide ones: the same material looks different
    in the old town and on the industrial estate, so one district's images do not teach the others."""
    jitter: float = 7.0
    """Standard deviation (in 0..255 units) of the per-object colour jitter."""
    district_tone: float = 0.10
    """Standard deviation of the per-district multiplicative colour shift (heterogeneity)."""
    vegetation_dryness: tuple[float, float] = (0.0, 0.5)
    """Range of a per-district blend from a material's colour toward a dry, yellowed tone."""
    sun_azimuth_deg: float = 135.0
    sun_elevation_deg: float = 48.0
    ambient: tuple[float, float, float] = (0.36, 0.38, 0.46)
    district_size_m: float = 210.0
    arterial_width_m: float = 11.0
    sensor_noise: float = 2.5
    illumination_amplitude: float = 0.10
    cloud_cover: float = 0.12
    """Fraction of the world under soft cloud shadows."""
    cloud_darkening: float = 0.35

    def palette(self, material: M, district: str | None) -> Palette:
        """The palette of ``material`` in a district of type ``district`` (or city-wide)."""
        if district is not None:
            override = self.district_palettes.get(district, {}).get(material)
            if override is not None:
                return override
        return self.palettes[material]

    def __post_init__(self) -> None:
        missing = [m.name for m in M if m not in self.palettes]
        if missing:
            raise ValueError(f"style '{self.name}' lacks palettes for {missing}")


_CARS_COMMON: Palette = (
    ((225, 225, 225), 0.25),
    ((30, 30, 35), 0.2),
    ((140, 140, 145), 0.2),
    ((160, 35, 30), 0.1),
    ((40, 60, 120), 0.1),
    ((190, 190, 200), 0.1),
    ((200, 170, 60), 0.05),
)

RIVERTON = Style(
    name="riverton",
    districts={
        "suburb": DistrictMix(0.25),
        "old_town": DistrictMix(0.17),
        "industrial": DistrictMix(0.18),
        "park": DistrictMix(0.12),
        "fields": DistrictMix(0.16),
        "forest": DistrictMix(0.05, size=0.6),
        "construction": DistrictMix(0.04, size=0.55),
    },
    palettes={
        M.ASPHALT: (((122, 121, 117), 0.7), ((106, 106, 104), 0.3)),
        M.CONCRETE: (((168, 163, 152), 0.6), ((150, 148, 142), 0.4)),
        M.PAVING: (((160, 140, 120), 0.5), ((140, 134, 126), 0.5)),
        M.TRACK: (((158, 146, 122), 1.0),),
        M.MARKING: (((235, 235, 228), 1.0),),
        M.ROOF_TILE: (((152, 78, 62), 0.45), ((124, 66, 56), 0.25), ((98, 98, 104), 0.2), ((150, 120, 95), 0.1)),
        M.ROOF_FLAT: (((142, 141, 138), 0.35), ((172, 170, 163), 0.3), ((108, 108, 110), 0.2), ((205, 204, 198), 0.15)),
        M.ROOF_METAL: (((150, 156, 162), 0.5), ((112, 126, 142), 0.3), ((170, 110, 90), 0.2)),
        M.ROOF_GREEN: (((98, 116, 72), 0.6), ((120, 128, 80), 0.4)),
        M.GRASS: (((112, 130, 74), 0.6), ((128, 138, 82), 0.4)),
        M.MEADOW: (((142, 140, 88), 0.6), ((120, 128, 76), 0.4)),
        M.CROP: (((92, 124, 60), 0.35), ((150, 144, 82), 0.3), ((118, 138, 66), 0.2), ((170, 150, 95), 0.15)),
        M.TREE_BROADLEAF: (((68, 92, 52), 0.6), ((84, 100, 58), 0.4)),
        M.TREE_CONIFER: (((52, 74, 50), 1.0),),
        M.CAR: _CARS_COMMON,
        M.WATER: (((72, 88, 82), 0.6), ((60, 78, 86), 0.4)),
        M.SOIL: (((142, 118, 92), 0.6), ((118, 100, 82), 0.4)),
        M.CLUTTER_OBJECT: (((150, 96, 60), 0.3), ((64, 92, 130), 0.2), ((90, 120, 80), 0.2), ((170, 170, 165), 0.3)),
    },
    district_palettes={
        "old_town": {
            M.ROOF_TILE: (((150, 72, 55), 0.5), ((128, 60, 48), 0.3), ((165, 95, 70), 0.2)),
            M.ROOF_FLAT: (((122, 116, 110), 1.0),),
            M.PAVING: (((150, 112, 92), 0.6), ((136, 120, 106), 0.4)),  # cobbles, close to the roofs
            M.ASPHALT: (((100, 98, 96), 1.0),),
        },
        "suburb": {
            M.ROOF_TILE: (((88, 90, 98), 0.45), ((150, 78, 62), 0.35), ((122, 100, 82), 0.2)),
            M.GRASS: (((94, 132, 62), 0.7), ((108, 140, 70), 0.3)),
            M.CONCRETE: (((180, 174, 162), 1.0),),
            M.WATER: (((92, 168, 178), 1.0),),  # swimming pools
            M.ASPHALT: (((92, 92, 94), 1.0),),
        },
        "industrial": {
            M.ROOF_FLAT: (((168, 168, 164), 0.4), ((188, 186, 180), 0.3), ((142, 142, 140), 0.3)),
            M.ROOF_METAL: (((124, 140, 160), 0.6), ((160, 165, 170), 0.4)),
            M.CONCRETE: (((170, 166, 158), 0.6), ((152, 151, 148), 0.4)),  # close to the flat roofs
            M.ASPHALT: (((130, 129, 126), 1.0),),
            M.GRASS: (((142, 140, 92), 1.0),),
            M.CLUTTER_OBJECT: (((160, 82, 50), 0.3), ((52, 92, 140), 0.3), ((72, 122, 72), 0.2), ((182, 160, 62), 0.2)),
        },
        "fields": {
            M.CROP: (((120, 150, 60), 0.3), ((176, 160, 92), 0.3), ((150, 130, 82), 0.2), ((90, 116, 56), 0.2)),
            M.SOIL: (((150, 124, 94), 0.5), ((122, 100, 76), 0.5)),
            M.MEADOW: (((152, 150, 96), 1.0),),
            M.TRACK: (((172, 160, 132), 1.0),),
            M.TREE_BROADLEAF: (((82, 100, 56), 1.0),),
        },
        "forest": {
            M.TREE_BROADLEAF: (((60, 84, 50), 0.6), ((72, 92, 52), 0.4)),
            M.TREE_CONIFER: (((44, 64, 44), 1.0),),
            M.MEADOW: (((108, 124, 70), 1.0),),
        },
        "park": {
            M.GRASS: (((88, 140, 60), 0.7), ((100, 146, 66), 0.3)),
            M.WATER: (((50, 70, 76), 1.0),),
            M.TREE_BROADLEAF: (((70, 106, 56), 1.0),),
        },
        "construction": {
            M.SOIL: (((176, 150, 110), 0.6), ((150, 130, 100), 0.4)),  # sandy, like dry crops
            M.CONCRETE: (((186, 182, 176), 1.0),),
            M.ROOF_FLAT: (((170, 170, 170), 1.0),),
        },
    },
    sun_azimuth_deg=135.0,
    sun_elevation_deg=48.0,
)

ASHFORD = Style(
    name="ashford",
    districts={
        "suburb": DistrictMix(0.34),
        "old_town": DistrictMix(0.28),
        "industrial": DistrictMix(0.12),
        "park": DistrictMix(0.20),
        "fields": DistrictMix(0.06),
    },
    palettes={
        M.ASPHALT: (((82, 84, 90), 0.8), ((95, 96, 100), 0.2)),
        M.CONCRETE: (((188, 184, 178), 1.0),),
        M.PAVING: (((178, 150, 130), 1.0),),
        M.TRACK: (((170, 150, 115), 1.0),),
        M.MARKING: (((240, 240, 240), 1.0),),
        M.ROOF_TILE: (((188, 92, 56), 0.7), ((168, 64, 44), 0.3)),
        M.ROOF_FLAT: (((92, 92, 98), 0.6), ((120, 118, 118), 0.4)),
        M.ROOF_METAL: (((130, 150, 170), 1.0),),
        M.ROOF_GREEN: (((80, 120, 60), 1.0),),
        M.GRASS: (((78, 142, 58), 0.7), ((96, 150, 66), 0.3)),
        M.MEADOW: (((110, 150, 70), 1.0),),
        M.CROP: (((96, 152, 62), 0.6), ((150, 160, 80), 0.4)),
        M.TREE_BROADLEAF: (((40, 98, 42), 0.7), ((56, 110, 48), 0.3)),
        M.TREE_CONIFER: (((34, 80, 44), 1.0),),
        M.CAR: _CARS_COMMON,
        M.WATER: (((48, 78, 122), 1.0),),
        M.SOIL: (((120, 96, 70), 1.0),),
        M.CLUTTER_OBJECT: (((160, 80, 50), 0.5), ((60, 80, 140), 0.5)),
    },
    vegetation_dryness=(0.0, 0.15),
    sun_azimuth_deg=210.0,
    sun_elevation_deg=40.0,
    district_tone=0.05,
)

STYLES: dict[str, Style] = {s.name: s for s in (RIVERTON, ASHFORD)}
"""All built-in styles by name."""
