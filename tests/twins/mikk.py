"""Twin of native/kernels.cpp's MikkTSpace (was normalkit.tangents._mikk_kernel; numba): the algorithm (Mikkelsen
2008, reference mikktspace.c) on flat arrays.

Same stages and rules as the reference, in float32 like it: split quads on the shorter UV diagonal;
weld corners with equal (P, N, UV); mark triangles with two equal positions degenerate; per good
triangle the first-order derivatives vOs, vOt, their magnitudes and the orientation flag; force both
halves of a quad to one orientation; pair edges between triangles; grow the groups around each vertex
(edge connectivity, same orientation; "group with anything" triangles take the first group that
reaches them, in the reference's order); angle-weighted projected tangents per sub-group (threshold
180 degrees); average the two tangent spaces of shared quad corners; degenerate triangles copy a
tangent space from a good corner with the same welded vertex.

The one order dependency is the reference's own: which group reaches a "group with anything"
triangle (no usable UV area) first decides its orientation.
"""

from __future__ import annotations

import math

import numba
import numpy as np

MARK_DEGENERATE = 1
QUAD_ONE_DEGEN_TRI = 2
GROUP_WITH_ANY = 4
ORIENT_PRESERVING = 8
FLT_MIN = np.float32(1.1754943508222875e-38)


@numba.njit(inline="always", cache=True)
def _not_zero(x):  # pragma: no cover
    return abs(x) > FLT_MIN


@numba.njit(inline="always", cache=True)
def _normalize_if(v):  # pragma: no cover - v: float32 (3,) in place; the reference's "if VNotZero(v) v = Normalize(v)"
    if _not_zero(v[0]) or _not_zero(v[1]) or _not_zero(v[2]):
        inv = np.float32(1.0) / np.float32(math.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]))
        v[0] *= inv
        v[1] *= inv
        v[2] *= inv


@numba.njit(inline="always", cache=True)
def _project(src, n, out):  # pragma: no cover - out = normalize_if(src - n * dot(n, src))
    d = n[0] * src[0] + n[1] * src[1] + n[2] * src[2]
    out[0] = src[0] - d * n[0]
    out[1] = src[1] - d * n[1]
    out[2] = src[2] - d * n[2]
    _normalize_if(out)


@numba.njit(inline="always", cache=True)
def _diagonals2(attr, row, o, ncomp):  # pragma: no cover
    """Squared lengths of a quad's diagonals 0-2 and 1-3 in ``attr`` (float32, like the reference)."""
    d02 = np.float32(0.0)
    d13 = np.float32(0.0)
    for c in range(ncomp):
        a = attr[row[o + 2], c] - attr[row[o], c]
        b = attr[row[o + 3], c] - attr[row[o + 1], c]
        d02 += a * a
        d13 += b * b
    return d02, d13


@numba.njit(cache=True)
def _split_faces(face_start, face_size, uv, pos, row):  # pragma: no cover
    """Triangles (corner indices), their original face, local corner numbers (vert_num)."""
    nf = face_start.shape[0]
    ntri = 0
    for f in range(nf):
        ntri += 1 if face_size[f] == 3 else 2
    tri = np.empty((ntri, 3), np.int64)
    org = np.empty(ntri, np.int64)
    vnum = np.empty((ntri, 3), np.int64)
    t = 0
    for f in range(nf):
        o = face_start[f]
        if face_size[f] == 3:
            for k in range(3):
                tri[t, k] = o + k
                vnum[t, k] = k
            org[t] = f
            t += 1
            continue
        d02, d13 = _diagonals2(uv, row, o, 2)
        if d02 < d13:  # split along the shorter diagonal in UV space, then in position space
            diag02 = True
        elif d13 < d02:
            diag02 = False
        else:
            p02, p13 = _diagonals2(pos, row, o, 3)
            diag02 = not (p13 < p02)
        la = (0, 1, 2) if diag02 else (0, 1, 3)
        lb = (0, 2, 3) if diag02 else (1, 2, 3)
        for k in range(3):
            tri[t, k] = o + la[k]
            vnum[t, k] = la[k]
            tri[t + 1, k] = o + lb[k]
            vnum[t + 1, k] = lb[k]
        org[t] = f
        org[t + 1] = f
        t += 2
    return tri, org, vnum


@numba.njit(cache=True, parallel=True)
def _pair_edges(tw, count, star, nbr, nblocks):  # pragma: no cover
    """Per lower vertex: its edges to higher vertices, in triangle order; each unpaired edge pairs with the
    next reversed, unpaired one. An edge belongs to exactly one lower vertex, so blocks of vertices can run
    in parallel without touching each other's entries."""
    nverts = count.shape[0] - 1
    for blk in numba.prange(nblocks):
        buf = np.empty(16, np.int64)
        for lo in range(blk * nverts // nblocks, (blk + 1) * nverts // nblocks):
            s0, s1 = count[lo], count[lo + 1]
            if 2 * (s1 - s0) > buf.shape[0]:
                buf = np.empty(2 * (s1 - s0) + 8, np.int64)
            n = 0
            for q in range(s0, s1):  # entries (triangle, edge) in triangle order
                f = star[q]
                for e in range(3):
                    a, b = tw[f, e], tw[f, (e + 1) % 3]
                    if (a == lo and b > lo) or (b == lo and a > lo):
                        buf[n] = f * 4 + e
                        n += 1
            for i in range(n):
                f, ea = buf[i] // 4, buf[i] % 4
                if nbr[f, ea] != -1:
                    continue
                a0, a1 = tw[f, ea], tw[f, (ea + 1) % 3]
                for j in range(i + 1, n):
                    t2, eb = buf[j] // 4, buf[j] % 4
                    b0, b1 = tw[t2, eb], tw[t2, (eb + 1) % 3]
                    if b0 == a1 and b1 == a0 and nbr[t2, eb] == -1:
                        nbr[f, ea] = t2
                        nbr[t2, eb] = f
                        break


@numba.njit(cache=True)
def _neighbours(tw, nverts):  # pragma: no cover
    ng = tw.shape[0]
    count = np.zeros(nverts + 1, np.int64)
    for g in range(ng):
        for k in range(3):
            count[tw[g, k] + 1] += 1
    for v in range(nverts):
        count[v + 1] += count[v]
    fill = count[:-1].copy()
    star = np.empty(3 * ng, np.int64)  # per vertex: its triangles in increasing order
    for g in range(ng):
        for k in range(3):
            v = tw[g, k]
            star[fill[v]] = g
            fill[v] += 1
    nbr = np.full((ng, 3), -1, np.int64)
    _pair_edges(tw, count, star, nbr, max(1, min(nverts, 256)))  # blocks: many per thread
    return nbr


@numba.njit(cache=True)
def _classify(pos, tri_c, org, row):  # pragma: no cover
    """Flags (degenerate, quad with one degenerate half) and the good / degenerate triangle lists."""
    nt_all = tri_c.shape[0]
    # degenerate triangles (two equal positions); good ones first, in their order
    flag = np.zeros(nt_all, np.int64)
    ndeg = 0
    for t in range(nt_all):
        a, b, c = row[tri_c[t, 0]], row[tri_c[t, 1]], row[tri_c[t, 2]]
        eq01 = pos[a, 0] == pos[b, 0] and pos[a, 1] == pos[b, 1] and pos[a, 2] == pos[b, 2]
        eq02 = pos[a, 0] == pos[c, 0] and pos[a, 1] == pos[c, 1] and pos[a, 2] == pos[c, 2]
        eq12 = pos[b, 0] == pos[c, 0] and pos[b, 1] == pos[c, 1] and pos[b, 2] == pos[c, 2]
        if eq01 or eq02 or eq12:
            flag[t] |= MARK_DEGENERATE
            ndeg += 1
    t = 0
    while t < nt_all - 1:  # quads with exactly one degenerate half
        if org[t] == org[t + 1]:
            da = (flag[t] & MARK_DEGENERATE) != 0
            db = (flag[t + 1] & MARK_DEGENERATE) != 0
            if da != db:
                flag[t] |= QUAD_ONE_DEGEN_TRI
                flag[t + 1] |= QUAD_ONE_DEGEN_TRI
            t += 2
        else:
            t += 1
    ng = nt_all - ndeg
    good = np.empty(ng, np.int64)
    bad = np.empty(ndeg, np.int64)
    gi = 0
    bi = 0
    for t in range(nt_all):
        if flag[t] & MARK_DEGENERATE:
            bad[bi] = t
            bi += 1
        else:
            good[gi] = t
            gi += 1
    return flag, good, bad


@numba.njit(cache=True, parallel=True)
def _tri_info(pos, uv, tri_c, org, flag, good, wid, first):  # pragma: no cover
    """InitTriInfo: welded corners, normalised derivatives, magnitudes and flags of the good triangles."""
    f32 = np.float32
    ng = good.shape[0]
    # per good triangle (indexed 0..ng-1 in the good order): welded corners, derivatives, flags
    tw = np.empty((ng, 3), np.int64)
    vos = np.zeros((ng, 3), np.float32)
    vot = np.zeros((ng, 3), np.float32)
    mags = np.zeros(ng, np.float32)
    magt = np.zeros(ng, np.float32)
    gflag = np.empty(ng, np.int64)
    for g in numba.prange(ng):
        t = good[g]
        for k in range(3):
            tw[g, k] = wid[tri_c[t, k]]
        gflag[g] = flag[t] | GROUP_WITH_ANY
        i0, i1, i2 = first[tw[g, 0]], first[tw[g, 1]], first[tw[g, 2]]
        t21x = uv[i1, 0] - uv[i0, 0]
        t21y = uv[i1, 1] - uv[i0, 1]
        t31x = uv[i2, 0] - uv[i0, 0]
        t31y = uv[i2, 1] - uv[i0, 1]
        area = t21x * t31y - t21y * t31x
        os_ = np.empty(3, np.float32)
        ot_ = np.empty(3, np.float32)
        for k in range(3):
            d1 = pos[i1, k] - pos[i0, k]
            d2 = pos[i2, k] - pos[i0, k]
            os_[k] = t31y * d1 - t21y * d2
            ot_[k] = -t31x * d1 + t21x * d2
        if area > 0:
            gflag[g] |= ORIENT_PRESERVING
        if _not_zero(area):
            abs_area = abs(area)
            len_os = f32(math.sqrt(os_[0] * os_[0] + os_[1] * os_[1] + os_[2] * os_[2]))
            len_ot = f32(math.sqrt(ot_[0] * ot_[0] + ot_[1] * ot_[1] + ot_[2] * ot_[2]))
            sgn = f32(1.0) if (gflag[g] & ORIENT_PRESERVING) else f32(-1.0)
            if _not_zero(len_os):
                for k in range(3):
                    vos[g, k] = (sgn / len_os) * os_[k]
            if _not_zero(len_ot):
                for k in range(3):
                    vot[g, k] = (sgn / len_ot) * ot_[k]
            mag_s = len_os / abs_area
            mag_t = len_ot / abs_area
            mags[g] = mag_s
            magt[g] = mag_t
            if _not_zero(mag_s) and _not_zero(mag_t):
                gflag[g] &= ~GROUP_WITH_ANY
    g = 0
    while g < ng - 1:  # force otherwise healthy quads to one orientation
        ta, tb = good[g], good[g + 1]
        if org[ta] == org[tb]:
            oa = (gflag[g] & ORIENT_PRESERVING) != 0
            ob = (gflag[g + 1] & ORIENT_PRESERVING) != 0
            if oa != ob:
                choose_first = (gflag[g + 1] & GROUP_WITH_ANY) != 0 or _tex_area(uv, first, tw, g) >= _tex_area(
                    uv, first, tw, g + 1)
                src, dst = (g, g + 1) if choose_first else (g + 1, g)
                gflag[dst] = (gflag[dst] & ~ORIENT_PRESERVING) | (gflag[src] & ORIENT_PRESERVING)
            g += 2
        else:
            g += 1
    return tw, vos, vot, mags, magt, gflag


@numba.njit(inline="always", cache=True)
def _push_neighbours(nbr, t, k, stack, sp):  # pragma: no cover
    """AssignRecur visits the neighbour across edge k ("left") before the one across edge k - 1 ("right"):
    on a stack, push right first. Returns the new stack size."""
    right = nbr[t, (k + 2) % 3]
    if right >= 0:
        stack[sp] = right
        sp += 1
    left = nbr[t, k]
    if left >= 0:
        stack[sp] = left
        sp += 1
    return sp


@numba.njit(cache=True)
def _groups(tw, gflag, nbr):  # pragma: no cover
    """Build4RuleGroups: (assigned group per corner, group vertex, orientation, member offsets, members)."""
    ng = tw.shape[0]
    # groups around each vertex (Build4RuleGroups / AssignRecur, with an explicit stack)
    assigned = np.full((ng, 3), -1, np.int64)
    grp_rep = np.empty(3 * ng, np.int64)
    grp_orient = np.empty(3 * ng, np.bool_)
    grp_start = np.empty(3 * ng + 1, np.int64)
    members = np.empty(3 * ng, np.int64)
    stack = np.empty(6 * ng + 2, np.int64)
    ngroups = 0
    nmem = 0
    for f in range(ng):
        if gflag[f] & GROUP_WITH_ANY:
            continue
        for i in range(3):
            if assigned[f, i] != -1:
                continue
            gid = ngroups
            ngroups += 1
            grp_rep[gid] = tw[f, i]
            orient = (gflag[f] & ORIENT_PRESERVING) != 0
            grp_orient[gid] = orient
            grp_start[gid] = nmem
            members[nmem] = f
            nmem += 1
            assigned[f, i] = gid
            sp = _push_neighbours(nbr, f, i, stack, 0)
            while sp > 0:
                sp -= 1
                t = stack[sp]
                k = 0 if tw[t, 0] == grp_rep[gid] else (1 if tw[t, 1] == grp_rep[gid] else 2)
                if assigned[t, k] != -1:
                    continue
                if gflag[t] & GROUP_WITH_ANY:
                    if assigned[t, 0] == -1 and assigned[t, 1] == -1 and assigned[t, 2] == -1:
                        gflag[t] = (gflag[t] & ~ORIENT_PRESERVING) | (ORIENT_PRESERVING if orient else 0)
                if ((gflag[t] & ORIENT_PRESERVING) != 0) != orient:
                    continue
                members[nmem] = t
                nmem += 1
                assigned[t, k] = gid
                sp = _push_neighbours(nbr, t, k, stack, sp)
    grp_start[ngroups] = nmem
    return assigned, grp_rep[:ngroups], grp_orient[:ngroups], grp_start[:ngroups + 1], members


@numba.njit(cache=True)
def _eval_tspace(sel, nsel, mem, gflag, tw, rep, pos, first, n, ps, pt, mags, magt, out_s, out_t, e1,
                 e2):  # pragma: no cover
    """EvalTspace over the members at positions ``sel[:nsel]`` (sorted by triangle): angle-weighted sums of
    the projected derivatives, normalised. Returns (magS, magT)."""
    f32 = np.float32
    out_s[:] = 0
    out_t[:] = 0
    ms = f32(0.0)
    mt = f32(0.0)
    angle_sum = f32(0.0)
    for q in range(nsel):
        m = sel[q]
        t = mem[m]
        if gflag[t] & GROUP_WITH_ANY:  # only valid triangles add their contribution
            continue
        i = 0 if tw[t, 0] == rep else (1 if tw[t, 1] == rep else 2)
        c0 = first[tw[t, (i + 2) % 3]]
        c1 = first[tw[t, i]]
        c2 = first[tw[t, (i + 1) % 3]]
        for k in range(3):
            e1[k] = pos[c0, k] - pos[c1, k]
            e2[k] = pos[c2, k] - pos[c1, k]
        _project(e1, n, e1)
        _project(e2, n, e2)
        fc = e1[0] * e2[0] + e1[1] * e2[1] + e1[2] * e2[2]
        fc = min(max(fc, f32(-1.0)), f32(1.0))
        ang = f32(math.acos(np.float64(fc)))
        for k in range(3):
            out_s[k] += ang * ps[m, k]
            out_t[k] += ang * pt[m, k]
        ms += ang * mags[t]
        mt += ang * magt[t]
        angle_sum += ang
    _normalize_if(out_s)
    _normalize_if(out_t)
    if angle_sum > 0:
        ms /= angle_sum
        mt /= angle_sum
    return ms, mt


@numba.njit(cache=True, parallel=True)
def _subgroup_spaces(pos, nrm, org, good, tw, vos, vot, mags, magt, gflag, first, grp_rep, grp_start, members,
                     threshold_cos, nblocks, out_s, out_t, out_ms, out_mt):  # pragma: no cover
    """Phase A of GenerateTSpaces, in parallel over blocks of groups: for every group member (position q in
    ``members``) the tangent space of its sub-group: members whose projected derivatives agree within the
    threshold, "group with anything" triangles and the other half of its quad; each distinct sub-group is
    evaluated once per group."""
    ngroups = grp_rep.shape[0]
    kmax = 1
    for gid in range(ngroups):
        kmax = max(kmax, grp_start[gid + 1] - grp_start[gid])
    for blk in numba.prange(nblocks):
        n = np.empty(3, np.float32)
        e1 = np.empty(3, np.float32)
        e2 = np.empty(3, np.float32)
        res_s = np.empty(3, np.float32)
        res_t = np.empty(3, np.float32)
        ps = np.empty((kmax, 3), np.float32)
        pt = np.empty((kmax, 3), np.float32)
        by_tri = np.empty(kmax, np.int64)
        sel = np.empty(kmax, np.int64)
        sub_sel = np.empty((kmax, kmax), np.int64)
        sub_len = np.zeros(kmax, np.int64)
        sub_s = np.empty((kmax, 3), np.float32)
        sub_t = np.empty((kmax, 3), np.float32)
        sub_ms = np.empty(kmax, np.float32)
        sub_mt = np.empty(kmax, np.float32)
        for gid in range(blk * ngroups // nblocks, (blk + 1) * ngroups // nblocks):
            g0 = grp_start[gid]
            k_ = grp_start[gid + 1] - g0
            mem = members[g0:g0 + k_]
            rep = grp_rep[gid]
            for k in range(3):
                n[k] = nrm[first[rep], k]
            for m in range(k_):
                _project(vos[mem[m]], n, ps[m])
                _project(vot[mem[m]], n, pt[m])
            for m in range(k_):  # insertion sort of the (few) members by triangle number
                by_tri[m] = m
                j = m
                while j > 0 and mem[by_tri[j - 1]] > mem[by_tri[j]]:
                    by_tri[j - 1], by_tri[j] = by_tri[j], by_tri[j - 1]
                    j -= 1
            nsub = 0
            full = -1  # the sub-group holding every member (the usual case at 180 degrees)
            for m in range(k_):
                f = mem[m]
                cnt = 0
                for q in range(k_):  # in triangle order, so the selection comes out sorted
                    m2 = by_tri[q]
                    t = mem[m2]
                    anyf = ((gflag[f] | gflag[t]) & GROUP_WITH_ANY) != 0
                    cs = ps[m, 0] * ps[m2, 0] + ps[m, 1] * ps[m2, 1] + ps[m, 2] * ps[m2, 2]
                    ct = pt[m, 0] * pt[m2, 0] + pt[m, 1] * pt[m2, 1] + pt[m, 2] * pt[m2, 2]
                    if anyf or org[good[f]] == org[good[t]] or (cs > threshold_cos and ct > threshold_cos):
                        sel[cnt] = m2
                        cnt += 1
                found = full if cnt == k_ else -1  # a selection of all members is always by_tri[:k_]
                for s_ in range(nsub if found < 0 else 0):
                    if sub_len[s_] == cnt:
                        same = True
                        for q in range(cnt):
                            if sub_sel[s_, q] != sel[q]:
                                same = False
                                break
                        if same:
                            found = s_
                            break
                if found < 0:
                    found = nsub
                    nsub += 1
                    sub_len[found] = cnt
                    for q in range(cnt):
                        sub_sel[found, q] = sel[q]
                    ms, mt = _eval_tspace(sel, cnt, mem, gflag, tw, rep, pos, first, n, ps, pt, mags, magt,
                                          res_s, res_t, e1, e2)
                    for k in range(3):
                        sub_s[found, k] = res_s[k]
                        sub_t[found, k] = res_t[k]
                    sub_ms[found] = ms
                    sub_mt[found] = mt
                    if cnt == k_:
                        full = found
                for k in range(3):
                    out_s[g0 + m, k] = sub_s[found, k]
                    out_t[g0 + m, k] = sub_t[found, k]
                out_ms[g0 + m] = sub_ms[found]
                out_mt[g0 + m] = sub_mt[found]


@numba.njit(cache=True)
def _write_spaces(nc, face_start, org, vnum, good, assigned, grp_orient, grp_start, members, sp_s, sp_t, sp_ms,
                  sp_mt):  # pragma: no cover
    """Phase B, in the reference's group order: write each member's space into its face corner, or
    average it in (AvgTSpace) where the two halves of a quad share the corner."""
    f32 = np.float32
    ts_os = np.zeros((nc, 3), np.float32)
    ts_ot = np.zeros((nc, 3), np.float32)
    ts_ms = np.ones(nc, np.float32)
    ts_mt = np.ones(nc, np.float32)
    ts_os[:, 0] = 1.0  # the reference's default space for corners no group reaches
    ts_ot[:, 1] = 1.0
    ts_cnt = np.zeros(nc, np.int64)
    ts_orient = np.zeros(nc, np.bool_)
    res_s = np.empty(3, np.float32)
    res_t = np.empty(3, np.float32)
    for gid in range(grp_orient.shape[0]):
        for q in range(grp_start[gid], grp_start[gid + 1]):
            f = members[q]
            i = 0 if assigned[f, 0] == gid else (1 if assigned[f, 1] == gid else 2)
            slot = face_start[org[good[f]]] + vnum[good[f], i]
            if ts_cnt[slot] == 1:
                same = (ts_ms[slot] == sp_ms[q] and ts_mt[slot] == sp_mt[q]
                        and ts_os[slot, 0] == sp_s[q, 0] and ts_os[slot, 1] == sp_s[q, 1]
                        and ts_os[slot, 2] == sp_s[q, 2] and ts_ot[slot, 0] == sp_t[q, 0]
                        and ts_ot[slot, 1] == sp_t[q, 1] and ts_ot[slot, 2] == sp_t[q, 2])
                if not same:
                    for k in range(3):
                        res_s[k] = ts_os[slot, k] + sp_s[q, k]
                        res_t[k] = ts_ot[slot, k] + sp_t[q, k]
                    _normalize_if(res_s)
                    _normalize_if(res_t)
                    for k in range(3):
                        ts_os[slot, k] = res_s[k]
                        ts_ot[slot, k] = res_t[k]
                    ts_ms[slot] = f32(0.5) * (ts_ms[slot] + sp_ms[q])
                    ts_mt[slot] = f32(0.5) * (ts_mt[slot] + sp_mt[q])
                ts_cnt[slot] = 2
            else:
                for k in range(3):
                    ts_os[slot, k] = sp_s[q, k]
                    ts_ot[slot, k] = sp_t[q, k]
                ts_ms[slot] = sp_ms[q]
                ts_mt[slot] = sp_mt[q]
                ts_cnt[slot] = 1
            ts_orient[slot] = grp_orient[gid]
    return ts_os, ts_orient


@numba.njit(cache=True, parallel=True)
def _write_spaces_disjoint(nc, face_start, org, vnum, good, assigned, grp_orient, grp_start, members, sp_s,
                           sp_t):  # pragma: no cover
    """Phase B for meshes of triangles only: every face corner belongs to exactly one group, so the writes
    are disjoint (no quad corner to average) and can run in parallel."""
    ts_os = np.zeros((nc, 3), np.float32)
    ts_os[:, 0] = 1.0
    ts_orient = np.zeros(nc, np.bool_)
    for gid in numba.prange(grp_orient.shape[0]):
        for q in range(grp_start[gid], grp_start[gid + 1]):
            f = members[q]
            i = 0 if assigned[f, 0] == gid else (1 if assigned[f, 1] == gid else 2)
            slot = face_start[org[good[f]]] + vnum[good[f], i]
            for k in range(3):
                ts_os[slot, k] = sp_s[q, k]
            ts_orient[slot] = grp_orient[gid]
    return ts_os, ts_orient


def _tspaces(nc, pos, nrm, face_start, org, vnum, good, tw, vos, vot, mags, magt, gflag, first, assigned,
             grp_rep, grp_orient, grp_start, members, threshold_cos):  # pragma: no cover
    """GenerateTSpaces: sub-group spaces in parallel (phase A), then written in group order (phase B)."""
    nm = grp_start[-1] if len(grp_start) else 0
    sp_s = np.empty((nm, 3), np.float32)
    sp_t = np.empty((nm, 3), np.float32)
    sp_ms = np.empty(nm, np.float32)
    sp_mt = np.empty(nm, np.float32)
    nblocks = max(1, min(len(grp_rep), 8 * numba.get_num_threads()))
    _subgroup_spaces(pos, nrm, org, good, tw, vos, vot, mags, magt, gflag, first, grp_rep, grp_start, members,
                     threshold_cos, nblocks, sp_s, sp_t, sp_ms, sp_mt)
    if len(org) == 0 or org[-1] == len(org) - 1:  # one triangle per face: no quads, no shared corners
        return _write_spaces_disjoint(nc, face_start, org, vnum, good, assigned, grp_orient, grp_start, members[:nm],
                                      sp_s, sp_t)
    return _write_spaces(nc, face_start, org, vnum, good, assigned, grp_orient, grp_start, members[:nm], sp_s, sp_t,
                         sp_ms, sp_mt)


@numba.njit(cache=True)
def _degenerate(pos, face_start, tri_c, org, vnum, flag, good, bad, tw, wid, nverts, ts_os, ts_orient,
                row):  # pragma: no cover
    """DegenEpilogue: degenerate triangles copy a tangent space from a good corner of the same vertex."""
    ng = good.shape[0]
    ndeg = bad.shape[0]
    # degenerate triangles copy from the first good corner with the same welded vertex
    first_good = np.full(nverts, -1, np.int64)
    for g in range(ng):
        for k in range(3):
            if first_good[tw[g, k]] < 0:
                first_good[tw[g, k]] = 3 * g + k
    for bi in range(ndeg):
        t = bad[bi]
        if flag[t] & QUAD_ONE_DEGEN_TRI:
            continue
        for k in range(3):
            j = first_good[wid[tri_c[t, k]]]
            if j >= 0:
                sg, sk = j // 3, j % 3
                src = face_start[org[good[sg]]] + vnum[good[sg], sk]
                dst = face_start[org[t]] + vnum[t, k]
                ts_os[dst] = ts_os[src]
                ts_orient[dst] = ts_orient[src]
    for g in range(ng):  # the missing corner of a quad whose other half is degenerate
        t = good[g]
        if (flag[t] & QUAD_ONE_DEGEN_TRI) == 0:
            continue
        bits = (1 << vnum[t, 0]) | (1 << vnum[t, 1]) | (1 << vnum[t, 2])
        missing = 0
        if (bits & 2) == 0:
            missing = 1
        elif (bits & 4) == 0:
            missing = 2
        elif (bits & 8) == 0:
            missing = 3
        o = face_start[org[t]]
        dp = o + missing
        for k in range(3):
            sp_ = o + vnum[t, k]
            ra, rb = row[sp_], row[dp]
            if pos[ra, 0] == pos[rb, 0] and pos[ra, 1] == pos[rb, 1] and pos[ra, 2] == pos[rb, 2]:
                ts_os[dp] = ts_os[sp_]
                ts_orient[dp] = ts_orient[sp_]
                break
    return ts_os, ts_orient


def mikktspace_kernel(pos, nrm, uv, row, face_start, face_size, threshold_cos, wid, first):  # pragma: no cover
    """Tangent (c, 3) float32, orientation (c,) bool and degenerate count for every face corner.

    Attributes are rows of ``pos``, ``nrm``, ``uv``; corner c reads row ``row[c]`` (``arange`` for
    unindexed corners, the index buffer for a mesh). ``wid`` numbers the corners by equal (P, N, UV)
    (the reference's weld) and ``first`` gives a representative row of each number.
    """
    tri_c, org, vnum = _split_faces(face_start, face_size, uv, pos, row)
    flag, good, bad = _classify(pos, tri_c, org, row)
    tw, vos, vot, mags, magt, gflag = _tri_info(pos, uv, tri_c, org, flag, good, wid, first)
    nbr = _neighbours(tw, first.shape[0])
    assigned, grp_rep, grp_orient, grp_start, members = _groups(tw, gflag, nbr)
    ts_os, ts_orient = _tspaces(row.shape[0], pos, nrm, face_start, org, vnum, good, tw, vos, vot, mags, magt,
                                gflag, first, assigned, grp_rep, grp_orient, grp_start, members, threshold_cos)
    _degenerate(pos, face_start, tri_c, org, vnum, flag, good, bad, tw, wid, first.shape[0], ts_os, ts_orient,
                row)
    return ts_os, ts_orient, bad.shape[0]


@numba.njit(inline="always", cache=True)
def _tex_area(uv, first, tw, g):  # pragma: no cover - |signed UV area| * 2 of good triangle g (CalcTexArea)
    i0, i1, i2 = first[tw[g, 0]], first[tw[g, 1]], first[tw[g, 2]]
    a = (uv[i1, 0] - uv[i0, 0]) * (uv[i2, 1] - uv[i0, 1]) - (uv[i1, 1] - uv[i0, 1]) * (uv[i2, 0] - uv[i0, 0])
    return abs(a)
