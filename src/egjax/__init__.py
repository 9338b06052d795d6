"""egjax: differentiable JAX solver for growth and electroelastic instabilities of soft shells.

The public names are imported on first use (PEP 562), so that `import egjax` and the command line
start fast: a command loads only the modules it needs.
"""

import os as _os
import signal as _signal
import sys as _sys


def _interrupted_while_starting(signum, frame) -> None:
    """The `egjax` command, Ctrl-C while it imports JAX and egjax (before `egjax.cli.entry`
    installs its own handler): one line and exit 130, no traceback (nothing is written yet)."""
    _sys.stderr.write("egjax: error: interrupted\n")
    _os._exit(130)


if _os.path.basename(_sys.argv[0] if _sys.argv else "") == "egjax":  # the console script, nothing else
    try:
        if _signal.getsignal(_signal.SIGINT) is _signal.default_int_handler:  # (a background job ignores it)
            _signal.signal(_signal.SIGINT, _interrupted_while_starting)
    except ValueError:  # not the main thread: not the command's start
        pass

import jax as _jax  # noqa: E402 - after the Ctrl-C handler of the command's start

_jax.config.update("jax_enable_x64", True)

from importlib import import_module as _import_module  # noqa: E402 - (the same)
from importlib.metadata import PackageNotFoundError as _PNF, version as _version  # noqa: E402 - (the same)
from typing import TYPE_CHECKING as _TYPE_CHECKING  # noqa: E402 - (the same)

# public name -> private module that defines it
_EXPORTS = {
    "limit_points": "_limits",
    "Limits": "_limits",
    "branch": "_limits",
    "fold_value": "_limits",
    "first_events": "_events",
    "critical_loads": "_load_path",
    "critical_load": "_load_path",
    "load_at": "_load_path",
    "LoadPath": "_load_path",
    "LoadSearch": "_load_path",
    "EVENTS": "_events",
    "METHOD_FAILURES": "_results",
    "CODES": "_results",
    "RANGES": "_checks",
    "solve_point": "_api",
    "default_method": "_methods._choice",
    "Auto": "_methods._choice",
    "solve_points": "_api",
    "CGRSolution": "_api",
    "critical_ratios": "_api",
    "BaseState": "_base_state",
    "base_state": "_continuation",
    "base_state_at": "_base_state",
    "base_state_for_stretch": "_base_state",
    "pressure_voltage": "_base_state",
    "profile": "_base_state",
    "voltage_for_stretch": "_base_state",
    "Critical": "_critical",
    "Extreme": "_critical",
    "GrowthSearch": "_critical",
    "critical_modes": "_api",
    "extreme": "_critical",
    "path_eta": "_kinematics",
    "path_gamma": "_kinematics",
    "omega": "_constitutive",
    "omega_elastic": "_constitutive",
    "AbstractImpedanceMethod": "_methods",
    "DeterminantShooting": "_methods",
    "LambdaRiccati": "_methods",
    "METHOD_NAMES": "_methods",
    "InnerRiccati": "_methods",
    "OuterOrthonormal": "_methods",
    "OuterRiccati": "_methods",
    "TabulatedRiccati": "_methods",
    "Integrator": "_methods",
    "inner_impedance": "_impedance",
    "stroh_matrix": "_impedance",
    "ModeShape": "_modes",
    "mode_shape": "_modes",
    "elastic_moduli": "_constitutive",
    "electroelastic_moduli": "_constitutive",
    "moduli_principal": "_constitutive",
    "principal_components": "_constitutive",
    "ExtremeSensitivity": "_sensitivity",
    "SensitivityMap": "_sensitivity",
    "extreme_sensitivity": "_sensitivity",
    "sensitivity_map": "_sensitivity",
    "critical_eta": "_sensitivity",
    "critical_ratio": "_sensitivity",
    "sensitivity": "_sensitivity",
    "local_cluster": "_distributed",
    "worker_env": "_distributed",
    "export_netcdf": "_distributed",
    "SweepIncomplete": "_distributed",
    "ConfigError": "_sweep.config",
    "SweepConfig": "_sweep.config",
    "load_sweep_config": "_sweep.config",
    "sweep": "_sweep.driver",
    "Chandrupatla": "_rootfind",
    "RESULTS": "_results",
    "status_name": "_results",
    "status_code": "_results",
    "AbstractConvention": "_scene",
    "AbstractMaterial": "_energies",
    "AbstractDielectric": "_energies",
    "Consistent": "_scene",
    "Electric": "_energies",
    "ElectricK6": "_energies",
    "SaturatingDielectric": "_energies",
    "Gent": "_energies",
    "GentGent": "_energies",
    "MooneyRivlin": "_energies",
    "NeoHookean": "_energies",
    "Ogden": "_energies",
    "energy_from_function": "_energies",
    "MATERIALS": "_energies",
    "DIELECTRICS": "_energies",
    "check_choice": "_energies",
    "ChoiceError": "_energies",
    "CONVENTIONS": "_scene",
    "Paper": "_scene",
    "Scene": "_scene",
    "make_scene": "_scene",
    "scene_params": "_scene",
    "DEFAULT_SCENE": "_scenes",
    "SECTION_52": "_scenes",
    "SCENES": "_scenes",
    "ReferenceScene": "_scenes",
    "SolverSettings": "_settings",
    "refine_rtol": "_settings",
    "replace": "_settings",
    "ParameterError": "_checks",
    "base_profile": "_profiles",
}
__all__ = sorted(_EXPORTS)


def __getattr__(name):
    if name in _EXPORTS:
        value = getattr(_import_module(f".{_EXPORTS[name]}", __name__), name)
        globals()[name] = value
        return value
    if name.startswith("_") and not name.startswith("__"):  # a private submodule, e.g. egjax._stroh
        try:
            return _import_module(f".{name}", __name__)
        except ModuleNotFoundError:
            pass
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(_EXPORTS))


if _TYPE_CHECKING:  # pragma: no cover - static analysers see the real imports
    from ._api import (
        CGRSolution as CGRSolution,
        critical_modes as critical_modes,
        critical_ratios as critical_ratios,
        solve_point as solve_point,
        solve_points as solve_points,
    )
    from ._base_state import (
        BaseState as BaseState,
        base_state_at as base_state_at,
        base_state_for_stretch as base_state_for_stretch,
        pressure_voltage as pressure_voltage,
        profile as profile,
        voltage_for_stretch as voltage_for_stretch,
    )
    from ._checks import RANGES as RANGES, ParameterError as ParameterError
    from ._constitutive import (
        elastic_moduli as elastic_moduli,
        electroelastic_moduli as electroelastic_moduli,
        moduli_principal as moduli_principal,
        omega as omega,
        omega_elastic as omega_elastic,
        principal_components as principal_components,
    )
    from ._continuation import base_state as base_state
    from ._critical import (
        Critical as Critical,
        Extreme as Extreme,
        GrowthSearch as GrowthSearch,
        extreme as extreme,
    )
    from ._distributed import (
        SweepIncomplete as SweepIncomplete,
        export_netcdf as export_netcdf,
        local_cluster as local_cluster,
        worker_env as worker_env,
    )
    from ._energies import (
        DIELECTRICS as DIELECTRICS,
        MATERIALS as MATERIALS,
        AbstractDielectric as AbstractDielectric,
        AbstractMaterial as AbstractMaterial,
        ChoiceError as ChoiceError,
        Electric as Electric,
        ElectricK6 as ElectricK6,
        Gent as Gent,
        GentGent as GentGent,
        MooneyRivlin as MooneyRivlin,
        NeoHookean as NeoHookean,
        Ogden as Ogden,
        SaturatingDielectric as SaturatingDielectric,
        check_choice as check_choice,
        energy_from_function as energy_from_function,
    )
    from ._events import EVENTS as EVENTS, first_events as first_events
    from ._impedance import inner_impedance as inner_impedance, stroh_matrix as stroh_matrix
    from ._kinematics import path_eta as path_eta, path_gamma as path_gamma
    from ._limits import Limits as Limits, branch as branch, fold_value as fold_value, limit_points as limit_points
    from ._load_path import (
        LoadPath as LoadPath,
        LoadSearch as LoadSearch,
        critical_load as critical_load,
        critical_loads as critical_loads,
        load_at as load_at,
    )
    from ._methods import (
        METHOD_NAMES as METHOD_NAMES,
        AbstractImpedanceMethod as AbstractImpedanceMethod,
        DeterminantShooting as DeterminantShooting,
        InnerRiccati as InnerRiccati,
        Integrator as Integrator,
        LambdaRiccati as LambdaRiccati,
        OuterOrthonormal as OuterOrthonormal,
        OuterRiccati as OuterRiccati,
        TabulatedRiccati as TabulatedRiccati,
    )
    from ._methods._choice import Auto as Auto, default_method as default_method
    from ._modes import ModeShape as ModeShape, mode_shape as mode_shape
    from ._profiles import base_profile as base_profile
    from ._results import (
        CODES as CODES,
        METHOD_FAILURES as METHOD_FAILURES,
        RESULTS as RESULTS,
        status_code as status_code,
        status_name as status_name,
    )
    from ._rootfind import Chandrupatla as Chandrupatla
    from ._scene import (
        CONVENTIONS as CONVENTIONS,
        AbstractConvention as AbstractConvention,
        Consistent as Consistent,
        Paper as Paper,
        Scene as Scene,
        make_scene as make_scene,
        scene_params as scene_params,
    )
    from ._scenes import (
        DEFAULT_SCENE as DEFAULT_SCENE,
        SCENES as SCENES,
        SECTION_52 as SECTION_52,
        ReferenceScene as ReferenceScene,
    )
    from ._sensitivity import (
        ExtremeSensitivity as ExtremeSensitivity,
        SensitivityMap as SensitivityMap,
        critical_eta as critical_eta,
        critical_ratio as critical_ratio,
        extreme_sensitivity as extreme_sensitivity,
        sensitivity as sensitivity,
        sensitivity_map as sensitivity_map,
    )
    from ._settings import SolverSettings as SolverSettings, refine_rtol as refine_rtol, replace as replace
    from ._sweep.config import (
        ConfigError as ConfigError,
        SweepConfig as SweepConfig,
        load_sweep_config as load_sweep_config,
    )
    from ._sweep.driver import sweep as sweep

try:
    __version__ = _version("egjax")
except _PNF:  # pragma: no cover
    __version__ = "0.0.0"
