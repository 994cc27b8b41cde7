"""``ds.geosim``: one-line access to a results dataset in a notebook.

>>> import xarray as xr, geosim.results.accessor  # registers the accessor
>>> ds = xr.open_dataset("out/tunnel_void/results.nc")
>>> ds.geosim.lining(stage="line")          # thrust, shear, moment at the middle section
>>> ds.geosim.plot_lining(stage="line")     # a matplotlib figure of the three
"""

from __future__ import annotations

import xarray as xr


@xr.register_dataset_accessor("geosim")
class GeosimAccessor:
    def __init__(self, ds: xr.Dataset):
        self._ds = ds

    def lining(self, stage=None, section: float | None = None) -> xr.Dataset:
        """Thrust, shear and moment round the lining at one section (nearest to ``section``,
        default the middle one) for one stage (name or index; default: all stages)."""
        ds = self._ds
        sec = (ds["section"].values[ds.sizes["section"] // 2] if section is None else section)
        out = ds[["lining_thrust", "lining_shear", "lining_moment"]].sel(section=sec,
                                                                          method="nearest")
        if stage is None:
            return out
        return out.isel(stage=stage) if isinstance(stage, int) else out.sel(stage=stage)

    def plot_lining(self, stage=None, section: float | None = None):
        """Figure of thrust, shear and moment against the angle from the crown."""
        import matplotlib.pyplot as plt

        data = self.lining(stage, section)
        fig, axes = plt.subplots(3, 1, figsize=(7, 8), sharex=True)
        for ax, name in zip(axes, ["lining_thrust", "lining_shear", "lining_moment"],
                            strict=True):
            v = data[name]
            if "stage" in v.dims:
                for st in v["stage"].values:
                    v.sel(stage=st).plot(ax=ax, label=str(st))
                ax.legend(fontsize=7)
            else:
                v.plot(ax=ax)
            ax.set_ylabel(f"{name.split('_')[1]} ({v.attrs.get('units', '')})")
            ax.grid(alpha=0.3)
        axes[-1].set_xlabel("angle from the crown (degrees)")
        fig.tight_layout()
        return fig
