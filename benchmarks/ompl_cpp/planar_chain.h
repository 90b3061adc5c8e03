// A planar serial chain for OMPL's C++ TSRRT: forward kinematics, collision checking and inverse kinematics.
//
// The chain: N links of lengths l_k [m] from a base point b [m]; joint k turns link k relative to link k-1
// (link 0 relative to the base angle phi_b [rad]), so the absolute angle of link k is
//     phi_k = phi_b + q_0 + ... + q_k
// and its joints are p_0 = b, p_{k+1} = p_k + l_k (cos phi_k, sin phi_k); p_N is the end effector.
//
// Collision, as ompl-taskspace's planar arm defines it: every link is a capsule of radius r around the segment
// [p_k, p_{k+1}]. A link touches a box when the segment's distance to the box is <= r, a disc of radius R when the
// distance from its centre to the segment is <= R + r; with self collision on, links k and j >= k + 2 touch when
// the distance between their segments is <= 2 r (neighbours share a joint and are not checked). Optional world
// bounds keep every joint point inside an axis-aligned box.
//
// Inverse kinematics (lift): FABRIK-style alternating passes on the joint points, seeded by the seed posture's
// points. The backward pass puts the end effector on the target and walks to the base, putting each joint at its
// link length from the next one along the line joining them; the forward pass pins the base and walks out again.
// Each pass keeps every link length exact and moves every joint as little as its neighbour's new place allows, so
// the posture stays near the seed; for a target within reach the end effector's error falls within a few pass
// pairs (at most maxPasses are made: a lift fails when the error is still above the tolerance). The angles are then
// read back from the points (wrapped into [-pi, pi], clamped to the joint bounds) and the end effector recomputed
// from those angles: a lift succeeds only when that recomputed end effector is within the tolerance.
#pragma once

#include <algorithm>
#include <cmath>
#include <numeric>
#include <vector>

namespace planar
{
    struct Vec2
    {
        double x{0.0}, y{0.0};
    };

    inline Vec2 operator+(Vec2 a, Vec2 b) { return {a.x + b.x, a.y + b.y}; }
    inline Vec2 operator-(Vec2 a, Vec2 b) { return {a.x - b.x, a.y - b.y}; }
    inline Vec2 operator*(double s, Vec2 a) { return {s * a.x, s * a.y}; }
    inline double dot(Vec2 a, Vec2 b) { return a.x * b.x + a.y * b.y; }
    inline double cross(Vec2 a, Vec2 b) { return a.x * b.y - a.y * b.x; }
    inline double norm(Vec2 a) { return std::sqrt(dot(a, a)); }

    //! Distance from point p to the segment [a, b] [m].
    inline double pointSegment(Vec2 p, Vec2 a, Vec2 b)
    {
        Vec2 ab = b - a;
        double den = dot(ab, ab);
        double t = den > 0.0 ? std::clamp(dot(p - a, ab) / den, 0.0, 1.0) : 0.0;
        return norm(p - (a + t * ab));
    }

    //! Distance between the segments [a, b] and [c, d] [m]: zero when they cross, otherwise the smallest of the
    //! four endpoint-to-segment distances (exact for two segments that do not cross).
    inline double segmentSegment(Vec2 a, Vec2 b, Vec2 c, Vec2 d)
    {
        double d1 = cross(b - a, c - a), d2 = cross(b - a, d - a);
        double d3 = cross(d - c, a - c), d4 = cross(d - c, b - c);
        if (d1 * d2 < 0.0 && d3 * d4 < 0.0)
            return 0.0;
        return std::min(std::min(pointSegment(a, c, d), pointSegment(b, c, d)),
                        std::min(pointSegment(c, a, b), pointSegment(d, a, b)));
    }

    //! A box: centre, half sizes [m] and yaw [rad].
    struct Box
    {
        Vec2 centre;
        double hx{0.0}, hy{0.0}, yaw{0.0};
        double c{1.0}, s{0.0};  // cos and sin of yaw

        Box(Vec2 centre_, double hx_, double hy_, double yaw_)
          : centre(centre_), hx(hx_), hy(hy_), yaw(yaw_), c(std::cos(yaw_)), s(std::sin(yaw_))
        {
        }

        //! p in the box's frame.
        Vec2 local(Vec2 p) const
        {
            Vec2 d = p - centre;
            return {c * d.x + s * d.y, -s * d.x + c * d.y};
        }

        //! Distance from a point (box frame) to the box, 0 inside [m].
        double pointDistance(Vec2 q) const
        {
            double dx = std::max(std::fabs(q.x) - hx, 0.0), dy = std::max(std::fabs(q.y) - hy, 0.0);
            return std::sqrt(dx * dx + dy * dy);
        }

        //! Distance from the segment [a, b] (world frame) to the box, 0 when the segment enters it [m]: a slab
        //! (Liang-Barsky) clip of a + t (b - a), t in [0, 1], for intersection; otherwise the smallest of the
        //! endpoints' distances to the box and the corners' distances to the segment (exact for a segment and a
        //! convex polygon that do not intersect).
        double segmentDistance(Vec2 a, Vec2 b) const
        {
            Vec2 la = local(a), lb = local(b), d = lb - la;
            double t0 = 0.0, t1 = 1.0;
            const double half[2] = {hx, hy};
            const double start[2] = {la.x, la.y}, dir[2] = {d.x, d.y};
            bool hit = true;
            for (int k = 0; k < 2 && hit; ++k)
            {
                if (dir[k] == 0.0)
                {
                    if (std::fabs(start[k]) > half[k])
                        hit = false;
                    continue;
                }
                double ta = (-half[k] - start[k]) / dir[k], tb = (half[k] - start[k]) / dir[k];
                t0 = std::max(t0, std::min(ta, tb));
                t1 = std::min(t1, std::max(ta, tb));
                if (t0 > t1)
                    hit = false;
            }
            if (hit)
                return 0.0;
            double dist = std::min(pointDistance(la), pointDistance(lb));
            for (double sx : {-1.0, 1.0})
                for (double sy : {-1.0, 1.0})
                    dist = std::min(dist, pointSegment({sx * hx, sy * hy}, la, lb));
            return dist;
        }
    };

    //! A disc: centre and radius [m].
    struct Disc
    {
        Vec2 centre;
        double r{0.0};
    };

    class Chain
    {
    public:
        std::vector<double> lengths;  // [m]
        Vec2 base;                    // [m]
        double baseAngle{0.0};        // [rad]
        double radius{0.0};           // capsule radius [m]
        std::vector<double> lower, upper;  // joint bounds [rad]
        std::vector<Box> boxes;
        std::vector<Disc> discs;
        bool selfCollision{false};
        bool hasWorldBounds{false};
        Vec2 worldLow, worldHigh;  // every joint point must lie in this box (when hasWorldBounds)

        unsigned int size() const { return static_cast<unsigned int>(lengths.size()); }

        double totalLength() const { return std::accumulate(lengths.begin(), lengths.end(), 0.0); }

        //! The N + 1 joint points of q (base first, end effector last) [m].
        void points(const double *q, std::vector<Vec2> &pts) const
        {
            const unsigned int n = size();
            pts.resize(n + 1);
            pts[0] = base;
            double phi = baseAngle;
            for (unsigned int k = 0; k < n; ++k)
            {
                phi += q[k];
                pts[k + 1] = pts[k] + lengths[k] * Vec2{std::cos(phi), std::sin(phi)};
            }
        }

        Vec2 endEffector(const double *q) const
        {
            std::vector<Vec2> pts;
            points(q, pts);
            return pts.back();
        }

        //! True when the chain at q touches nothing (module comment).
        bool isFree(const double *q) const
        {
            std::vector<Vec2> pts;
            points(q, pts);
            return pointsFree(pts);
        }

        bool pointsFree(const std::vector<Vec2> &pts) const
        {
            const unsigned int n = size();
            if (hasWorldBounds)
                for (const Vec2 &p : pts)
                    if (p.x < worldLow.x || p.x > worldHigh.x || p.y < worldLow.y || p.y > worldHigh.y)
                        return false;
            for (unsigned int k = 0; k < n; ++k)
            {
                const Vec2 a = pts[k], b = pts[k + 1];
                const Vec2 mid = 0.5 * (a + b);
                const double reach = 0.5 * lengths[k] + radius;  // every point of the capsule is this close to mid
                for (const Disc &d : discs)
                {
                    if (norm(mid - d.centre) > d.r + reach)
                        continue;  // broad phase: the capsule's bounding circle misses the disc
                    if (pointSegment(d.centre, a, b) <= d.r + radius)
                        return false;
                }
                for (const Box &box : boxes)
                {
                    Vec2 lm = box.local(mid);
                    if (std::fabs(lm.x) > box.hx + reach || std::fabs(lm.y) > box.hy + reach)
                        continue;  // broad phase: the capsule's bounding circle misses the box
                    if (box.segmentDistance(a, b) <= radius)
                        return false;
                }
            }
            if (selfCollision && n > 2)
                return !selfContact(pts);
            return true;
        }

        //! Sweep and prune over the link midpoints along x: links k and j can touch only if their midpoints are
        //! within l_k / 2 + l_j / 2 + 2 r, so only pairs whose midpoints' x differ by at most l_max + 2 r are
        //! tested exactly.
        bool selfContact(const std::vector<Vec2> &pts) const
        {
            const unsigned int n = size();
            std::vector<Vec2> mid(n);
            for (unsigned int k = 0; k < n; ++k)
                mid[k] = 0.5 * (pts[k] + pts[k + 1]);
            std::vector<unsigned int> order(n);
            std::iota(order.begin(), order.end(), 0u);
            std::sort(order.begin(), order.end(), [&](unsigned int i, unsigned int j) { return mid[i].x < mid[j].x; });
            const double lmax = *std::max_element(lengths.begin(), lengths.end());
            const double span = lmax + 2.0 * radius;
            for (unsigned int a = 0; a < n; ++a)
            {
                const unsigned int i = order[a];
                for (unsigned int b = a + 1; b < n; ++b)
                {
                    const unsigned int j = order[b];
                    if (mid[j].x - mid[i].x > span)
                        break;
                    if ((i > j ? i - j : j - i) < 2)
                        continue;
                    if (norm(mid[i] - mid[j]) > 0.5 * (lengths[i] + lengths[j]) + 2.0 * radius)
                        continue;
                    if (segmentSegment(pts[i], pts[i + 1], pts[j], pts[j + 1]) <= 2.0 * radius)
                        return true;
                }
            }
            return false;
        }

        //! Joint angles q whose end effector is within tol [m] of target, from the posture seed (module comment);
        //! false when the target is out of reach or the passes did not get within tol.
        bool lift(Vec2 target, const double *seed, double *q, double tol, unsigned int maxPasses) const
        {
            const unsigned int n = size();
            if (norm(target - base) > totalLength())
                return false;
            std::vector<Vec2> pts;
            points(seed, pts);
            std::vector<Vec2> dirs(n);  // the seed's link directions: used where two points coincide
            for (unsigned int k = 0; k < n; ++k)
                dirs[k] = (1.0 / lengths[k]) * (pts[k + 1] - pts[k]);
            for (unsigned int pass = 0; pass < maxPasses; ++pass)
            {
                if (norm(pts[n] - target) <= 0.5 * tol)
                    break;
                pts[n] = target;  // backward: from the end effector to the base
                for (unsigned int k = n; k-- > 0;)
                {
                    Vec2 d = pts[k] - pts[k + 1];
                    double len = norm(d);
                    Vec2 u = len > 1e-12 ? (1.0 / len) * d : -1.0 * dirs[k];
                    pts[k] = pts[k + 1] + lengths[k] * u;
                }
                pts[0] = base;  // forward: from the base to the end effector
                for (unsigned int k = 0; k < n; ++k)
                {
                    Vec2 d = pts[k + 1] - pts[k];
                    double len = norm(d);
                    Vec2 u = len > 1e-12 ? (1.0 / len) * d : dirs[k];
                    pts[k + 1] = pts[k] + lengths[k] * u;
                }
            }
            double prev = baseAngle;  // absolute angle of the previous link, from the clamped joints
            for (unsigned int k = 0; k < n; ++k)
            {
                Vec2 d = pts[k + 1] - pts[k];
                double rel = std::remainder(std::atan2(d.y, d.x) - prev, 2.0 * M_PI);  // in [-pi, pi]
                q[k] = std::clamp(rel, lower[k], upper[k]);
                prev += q[k];
            }
            return norm(endEffector(q) - target) <= tol;
        }
    };
}  // namespace planar
