"""The numeric stack a stage is trained with: every package on a step's path with its installed version, the CPU."""

from __future__ import annotations

from importlib import metadata

from learningflow.rl import provenance
from learningflow.rl.provenance import NUMERIC_PACKAGES, describe, numerics_environment


def test_the_environment_names_each_numeric_package_at_its_installed_version_and_the_cpu():
    env = numerics_environment()
    assert list(env["packages"]) == list(NUMERIC_PACKAGES)
    assert env["packages"]["numpy"] == metadata.version("numpy")
    assert env["packages"]["stable-baselines3"] == metadata.version("stable-baselines3")
    assert env["cpu"] and env["machine"] and env["python"].count(".") == 2
    env["packages"]["numpy"] = "changed"  # each call is a copy: a caller cannot change what later stages record
    assert numerics_environment()["packages"]["numpy"] == metadata.version("numpy")


def test_cpu_model_reads_the_name_and_a_digest_of_the_flags_and_falls_back_without_cpuinfo(tmp_path, monkeypatch):
    cpuinfo = tmp_path / "cpuinfo"
    head = "processor\t: 0\nvendor_id\t: AuthenticAMD\nmodel name\t: AMD EPYC 9B14\n"
    cpuinfo.write_text(head + "flags\t\t: fpu sse2 avx2 fma\n")
    name, flags = provenance.cpu_model(str(cpuinfo))
    assert name == "AMD EPYC 9B14" and len(flags) == 8
    cpuinfo.write_text(head + "flags\t\t: fma avx2 sse2 fpu\n")  # the same set in another order: the same digest
    assert provenance.cpu_model(str(cpuinfo)) == (name, flags)
    cpuinfo.write_text(head + "flags\t\t: fpu sse2 avx2 fma avx512f\n")  # one name, another instruction set
    assert provenance.cpu_model(str(cpuinfo))[1] != flags
    cpuinfo.unlink()  # no /proc (another OS): the platform's word, no digest
    monkeypatch.setattr(provenance.platform, "processor", lambda: "arm")
    assert provenance.cpu_model(str(cpuinfo)) == ("arm", "")


def test_describe_is_one_line_with_every_version():
    packages = {"torch": "2.13.0", "numpy": "2.4.6"}
    env = {"packages": packages, "cpu": "AMD EPYC", "machine": "x86_64", "python": "3.11.7"}
    assert describe(env) == "torch 2.13.0, numpy 2.4.6 on AMD EPYC (x86_64), Python 3.11.7"
    assert describe({**env, "cpu_flags": "1a2b3c4d"}) == (
        "torch 2.13.0, numpy 2.4.6 on AMD EPYC (x86_64, flags 1a2b3c4d), Python 3.11.7"
    )
