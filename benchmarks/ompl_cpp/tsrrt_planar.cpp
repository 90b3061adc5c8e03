// OMPL's own C++ geometric TSRRT on a planar-chain scene written by ompl-taskspace (an optional benchmark tool).
//
//   tsrrt_planar SCENE.json [--seed S] [--time T]   one TSRRT run; prints one JSON object on stdout
//   tsrrt_planar SCENE.json --check STATES.json     validity and end effector of each state of STATES.json
//
// SCENE.json (written by benchmarks/ts_rrt_vs_ompl_cpp.py from a problem of the package):
//   format "planar-chain-scene/1", n_links, link_lengths [m], base [m], base_angle [rad], joint_lower and
//   joint_upper [rad], link_radius [m], start [rad], obstacles (kind "box": centre, size (full) [m], yaw [rad];
//   kind "disc": centre, radius [m]), world_bounds (null or {low, high} [m]), task_bounds ({low, high} [m]: where
//   task points are sampled), goal [m], tolerance [m], self_collision, seed, time_limit [s].
//
// The OMPL side: the joint angles as a RealVectorStateSpace bounded by the joint bounds (Euclidean distance and
// linear interpolation), the validity of planar_chain.h, OMPL's state validity checking resolution 0.001 as in
// OMPL's PlanarManipulator demo, TSRRT's default range and goal bias (0.05), and
//   * a TaskSpaceConfig: project = the end effector's position, sample = uniform in task_bounds, lift = the
//     chain's FABRIK-style passes from the seed state (planar_chain.h) to 1e-4 m;
//   * the goal, a GoalSampleableRegion: satisfied when the end effector is within `tolerance` of `goal`; its
//     samples are lifts of the goal point from uniformly random seed postures, the first valid one of at most
//     200 tries (drawn in sampleGoal itself, with OMPL's seeded RNG: the same seed gives the same run).
//
// Output of a run: solved, exact, time (wall clock of solve) [s], cpu_time (process CPU time of solve) [s],
// nodes (the planner data's vertices), goal_distance (of the path's last state) [m], path_states, path_valid
// (every state and motion of the path re-checked), and the solve's counters: iterations (TSRRT's loop: one lift
// or one goal sample each), lifts and lift_failures (of task-space samples), validity_checks (all of them,
// the goal sampler's included), goal_samples and goal_sample_failures (no valid lift in 200 tries).
#include <chrono>
#include <climits>
#include <cstdio>
#include <ctime>
#include <iostream>
#include <memory>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include <boost/property_tree/json_parser.hpp>
#include <boost/property_tree/ptree.hpp>

#include <ompl/base/PlannerData.h>
#include <ompl/base/goals/GoalSampleableRegion.h>
#include <ompl/base/spaces/RealVectorStateSpace.h>
#include <ompl/config.h>
#include <ompl/geometric/SimpleSetup.h>
#include <ompl/geometric/planners/rrt/TSRRT.h>
#include <ompl/util/Console.h>
#include <ompl/util/RandomNumbers.h>

#include "planar_chain.h"

namespace ob = ompl::base;
namespace og = ompl::geometric;
namespace pt = boost::property_tree;
using planar::Vec2;

namespace
{
    constexpr double kLiftTolerance = 1e-4;      // [m]
    constexpr unsigned int kLiftPasses = 50;     // FABRIK pass pairs per lift
    constexpr unsigned int kGoalTries = 200;     // random seed postures per goal sample

    struct SceneError : std::runtime_error
    {
        using std::runtime_error::runtime_error;
    };

    std::vector<double> numbers(const pt::ptree &tree, const std::string &key)
    {
        auto node = tree.get_child_optional(key);
        if (!node)
            throw SceneError("missing key '" + key + "'");
        std::vector<double> out;
        for (const auto &item : *node)
        {
            if (!item.first.empty())
                throw SceneError("'" + key + "' must be a list of numbers");
            out.push_back(item.second.get_value<double>());
        }
        return out;
    }

    Vec2 point(const pt::ptree &tree, const std::string &key)
    {
        auto v = numbers(tree, key);
        if (v.size() != 2)
            throw SceneError("'" + key + "' must be 2 numbers, got " + std::to_string(v.size()));
        return {v[0], v[1]};
    }

    double number(const pt::ptree &tree, const std::string &key)
    {
        auto v = tree.get_optional<double>(key);
        if (!v)
            throw SceneError("missing or non-numeric key '" + key + "'");
        return *v;
    }

    struct Scene
    {
        planar::Chain chain;
        std::vector<double> start;
        Vec2 goal, taskLow, taskHigh;
        double tolerance{0.0};
        unsigned long seed{1};
        double timeLimit{60.0};
    };

    Scene readScene(const std::string &path)
    {
        pt::ptree tree;
        try
        {
            pt::read_json(path, tree);
        }
        catch (const pt::json_parser_error &e)
        {
            throw SceneError(e.what());
        }
        if (tree.get<std::string>("format", "") != "planar-chain-scene/1")
            throw SceneError("'format' must be \"planar-chain-scene/1\"");
        Scene s;
        planar::Chain &c = s.chain;
        c.lengths = numbers(tree, "link_lengths");
        const auto n = static_cast<std::size_t>(number(tree, "n_links"));
        if (n < 1 || c.lengths.size() != n)
            throw SceneError("'link_lengths' must have n_links = " + std::to_string(n) + " entries");
        for (double l : c.lengths)
            if (!(l > 0.0))
                throw SceneError("every link length must be positive");
        c.base = point(tree, "base");
        c.baseAngle = number(tree, "base_angle");
        c.radius = number(tree, "link_radius");
        c.lower = numbers(tree, "joint_lower");
        c.upper = numbers(tree, "joint_upper");
        s.start = numbers(tree, "start");
        if (c.lower.size() != n || c.upper.size() != n || s.start.size() != n)
            throw SceneError("'joint_lower', 'joint_upper' and 'start' must have n_links entries");
        for (std::size_t k = 0; k < n; ++k)
            if (!(c.lower[k] < c.upper[k]) || !std::isfinite(c.lower[k]) || !std::isfinite(c.upper[k]))
                throw SceneError("joint " + std::to_string(k) + ": the bounds must be finite with lower < upper");
        for (const auto &item : tree.get_child("obstacles", pt::ptree()))
        {
            const pt::ptree &o = item.second;
            std::string kind = o.get<std::string>("kind", "");
            if (kind == "box")
            {
                Vec2 size = point(o, "size");
                c.boxes.emplace_back(point(o, "centre"), 0.5 * size.x, 0.5 * size.y, o.get<double>("yaw", 0.0));
            }
            else if (kind == "disc")
                c.discs.push_back({point(o, "centre"), number(o, "radius")});
            else
                throw SceneError("unknown obstacle kind '" + kind + "'; valid kinds are: box, disc");
        }
        auto bounds = tree.get_child_optional("world_bounds");
        if (bounds && !bounds->empty())
        {
            c.hasWorldBounds = true;
            c.worldLow = point(*bounds, "low");
            c.worldHigh = point(*bounds, "high");
        }
        const pt::ptree &task = tree.get_child("task_bounds", pt::ptree());
        if (task.empty())
            throw SceneError("missing key 'task_bounds'");
        s.taskLow = point(task, "low");
        s.taskHigh = point(task, "high");
        c.selfCollision = tree.get<bool>("self_collision", false);
        s.goal = point(tree, "goal");
        s.tolerance = number(tree, "tolerance");
        s.seed = static_cast<unsigned long>(tree.get<double>("seed", 1.0));
        s.timeLimit = tree.get<double>("time_limit", 60.0);
        return s;
    }

    const double *values(const ob::State *state)
    {
        return state->as<ob::RealVectorStateSpace::StateType>()->values;
    }

    double *values(ob::State *state)
    {
        return state->as<ob::RealVectorStateSpace::StateType>()->values;
    }

    class ChainValidity : public ob::StateValidityChecker
    {
    public:
        ChainValidity(const ob::SpaceInformationPtr &si, const planar::Chain &chain)
          : ob::StateValidityChecker(si), chain_(chain)
        {
        }

        bool isValid(const ob::State *state) const override
        {
            ++checks;
            return si_->satisfiesBounds(state) && chain_.isFree(values(state));
        }

        mutable unsigned long checks{0};

    private:
        const planar::Chain &chain_;
    };

    class ChainTaskSpace : public og::TaskSpaceConfig
    {
    public:
        ChainTaskSpace(const planar::Chain &chain, Vec2 low, Vec2 high) : chain_(chain), low_(low), high_(high)
        {
        }

        int getDimension() const override { return 2; }

        void project(const ob::State *state, Eigen::Ref<Eigen::VectorXd> ts_proj) const override
        {
            Vec2 e = chain_.endEffector(values(state));
            ts_proj[0] = e.x;
            ts_proj[1] = e.y;
        }

        void sample(Eigen::Ref<Eigen::VectorXd> ts_proj) const override
        {
            ts_proj[0] = rng_.uniformReal(low_.x, high_.x);
            ts_proj[1] = rng_.uniformReal(low_.y, high_.y);
        }

        bool lift(const Eigen::Ref<Eigen::VectorXd> &ts_proj, const ob::State *seed, ob::State *state) const override
        {
            ++lifts;
            bool ok = chain_.lift({ts_proj[0], ts_proj[1]}, values(seed), values(state), kLiftTolerance, kLiftPasses);
            failures += ok ? 0 : 1;
            return ok;
        }

        mutable unsigned long lifts{0}, failures{0};

    private:
        const planar::Chain &chain_;
        Vec2 low_, high_;
        mutable ompl::RNG rng_;
    };

    class ChainGoal : public ob::GoalSampleableRegion
    {
    public:
        ChainGoal(const ob::SpaceInformationPtr &si, const planar::Chain &chain, Vec2 goal, double tolerance)
          : ob::GoalSampleableRegion(si), chain_(chain), goal_(goal), seed_(chain.size())
        {
            setThreshold(tolerance);
        }

        double distanceGoal(const ob::State *state) const override
        {
            return planar::norm(chain_.endEffector(values(state)) - goal_);
        }

        void sampleGoal(ob::State *state) const override
        {
            ++samples;
            for (unsigned int t = 0; t < kGoalTries; ++t)
            {
                for (unsigned int k = 0; k < chain_.size(); ++k)
                    seed_[k] = rng_.uniformReal(chain_.lower[k], chain_.upper[k]);
                if (chain_.lift(goal_, seed_.data(), values(state), kLiftTolerance, kLiftPasses) &&
                    si_->isValid(state))
                    return;
            }
            ++failures;  // the last lift (or seed) stays in state; TSRRT's motion check rejects it if invalid
        }

        unsigned int maxSampleCount() const override { return UINT_MAX; }

        mutable unsigned long samples{0}, failures{0};

    private:
        const planar::Chain &chain_;
        Vec2 goal_;
        mutable std::vector<double> seed_;
        mutable ompl::RNG rng_;
    };

    //! What a run counts: validity checks, lifts of task-space samples, goal samples.
    struct Counters
    {
        std::shared_ptr<ChainValidity> validity;
        std::shared_ptr<ChainTaskSpace> taskSpace;
        std::shared_ptr<ChainGoal> goal;
    };

    og::SimpleSetupPtr makeSetup(const Scene &scene, Counters *counters)
    {
        const unsigned int n = scene.chain.size();
        auto space = std::make_shared<ob::RealVectorStateSpace>(n);
        ob::RealVectorBounds bounds(n);
        for (unsigned int k = 0; k < n; ++k)
        {
            bounds.setLow(k, scene.chain.lower[k]);
            bounds.setHigh(k, scene.chain.upper[k]);
        }
        space->setBounds(bounds);
        auto ss = std::make_shared<og::SimpleSetup>(space);
        const ob::SpaceInformationPtr &si = ss->getSpaceInformation();
        auto validity = std::make_shared<ChainValidity>(si, scene.chain);
        ss->setStateValidityChecker(validity);
        si->setStateValidityCheckingResolution(0.001);
        if (counters != nullptr)
        {
            ob::ScopedState<> start(space);
            for (unsigned int k = 0; k < n; ++k)
                start[k] = scene.start[k];
            ss->addStartState(start);
            counters->validity = validity;
            counters->goal = std::make_shared<ChainGoal>(si, scene.chain, scene.goal, scene.tolerance);
            counters->taskSpace = std::make_shared<ChainTaskSpace>(scene.chain, scene.taskLow, scene.taskHigh);
            ss->setGoal(counters->goal);
            ss->setPlanner(std::make_shared<og::TSRRT>(si, counters->taskSpace));
        }
        return ss;
    }

    std::string jsonBool(bool b) { return b ? "true" : "false"; }

    int run(Scene &scene)
    {
        ompl::RNG::setSeed(scene.seed);  // before any OMPL RNG exists
        Counters counters;
        og::SimpleSetupPtr ss = makeSetup(scene, &counters);
        const ChainGoal &goal = *counters.goal;
        const ob::SpaceInformationPtr &si = ss->getSpaceInformation();
        ob::ScopedState<> start(si->getStateSpace());
        for (unsigned int k = 0; k < scene.chain.size(); ++k)
            start[k] = scene.start[k];
        std::ostringstream out;
        out.precision(9);
        out << "{\"planner\": \"TSRRT\", \"ompl_version\": \"" << OMPL_MAJOR_VERSION << "." << OMPL_MINOR_VERSION << "."
            << OMPL_PATCH_VERSION << "\", \"n_links\": "
            << scene.chain.size() << ", \"seed\": " << scene.seed << ", \"time_limit\": " << scene.timeLimit;
        if (!si->isValid(start.get()))
        {
            std::cout << out.str() << ", \"error\": \"invalid start\"}" << std::endl;
            return 3;
        }
        ss->setup();
        counters.validity->checks = 0;
        const std::clock_t c0 = std::clock();
        const auto t0 = std::chrono::steady_clock::now();
        ob::PlannerStatus status = ss->solve(scene.timeLimit);
        const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        const double cpu = static_cast<double>(std::clock() - c0) / CLOCKS_PER_SEC;
        const bool solved = ss->haveSolutionPath();
        const bool exact = solved && ss->haveExactSolutionPath();
        double goalDistance = -1.0;
        std::size_t pathStates = 0;
        bool pathValid = false;
        if (solved)
        {
            og::PathGeometric &path = ss->getSolutionPath();
            pathStates = path.getStateCount();
            goalDistance = goal.distanceGoal(path.getStates().back());
            pathValid = path.check() && si->distance(path.getState(0), start.get()) == 0.0;
        }
        ob::PlannerData data(si);
        ss->getPlannerData(data);
        out << ", \"status\": \"" << status.asString() << "\", \"solved\": " << jsonBool(solved)
            << ", \"exact\": " << jsonBool(exact) << ", \"time\": " << wall << ", \"cpu_time\": " << cpu
            << ", \"nodes\": " << data.numVertices() << ", \"goal_distance\": " << goalDistance
            << ", \"path_states\": " << pathStates << ", \"path_valid\": " << jsonBool(pathValid)
            << ", \"iterations\": " << counters.taskSpace->lifts + goal.samples
            << ", \"lifts\": " << counters.taskSpace->lifts << ", \"lift_failures\": " << counters.taskSpace->failures
            << ", \"validity_checks\": " << counters.validity->checks << ", \"goal_samples\": " << goal.samples
            << ", \"goal_sample_failures\": " << goal.failures << "}";
        std::cout << out.str() << std::endl;
        return 0;
    }

    int check(const Scene &scene, const std::string &statesPath)
    {
        pt::ptree tree;
        try
        {
            pt::read_json(statesPath, tree);
        }
        catch (const pt::json_parser_error &e)
        {
            throw SceneError(e.what());
        }
        og::SimpleSetupPtr ss = makeSetup(scene, nullptr);
        const ob::SpaceInformationPtr &si = ss->getSpaceInformation();
        si->setup();  // no start, goal or planner here: SimpleSetup::setup would pick a planner for a goal
        ob::ScopedState<> state(si->getStateSpace());
        std::ostringstream valid, ee;
        ee.precision(17);
        std::size_t count = 0;
        for (const auto &row : tree.get_child("states", pt::ptree()))
        {
            std::vector<double> q;
            for (const auto &v : row.second)
                q.push_back(v.second.get_value<double>());
            if (q.size() != scene.chain.size())
                throw SceneError(statesPath + ": state " + std::to_string(count) + " has " +
                                 std::to_string(q.size()) + " values, not n_links");
            for (unsigned int k = 0; k < q.size(); ++k)
                state[k] = q[k];
            Vec2 e = scene.chain.endEffector(q.data());
            valid << (count ? ", " : "") << jsonBool(si->isValid(state.get()));
            ee << (count ? ", " : "") << "[" << e.x << ", " << e.y << "]";
            ++count;
        }
        std::cout << "{\"valid\": [" << valid.str() << "], \"end_effector\": [" << ee.str() << "]}" << std::endl;
        return 0;
    }
}  // namespace

int main(int argc, char **argv)
{
    const std::string usage = "usage: tsrrt_planar SCENE.json [--seed S] [--time T] | SCENE.json --check STATES.json";
    if (argc < 2 || std::string(argv[1]) == "--help")
    {
        std::cerr << usage << std::endl;
        return argc < 2 ? 2 : 0;
    }
    ompl::msg::setLogLevel(ompl::msg::LOG_WARN);
    std::string scenePath = argv[1], checkPath;
    try
    {
        Scene scene = readScene(scenePath);
        for (int i = 2; i < argc; ++i)
        {
            std::string arg = argv[i];
            if (i + 1 >= argc)
                throw SceneError("option " + arg + " needs a value; " + usage);
            std::string value = argv[++i];
            std::size_t used = 0;
            try
            {
                if (arg == "--seed")
                    scene.seed = std::stoul(value, &used);
                else if (arg == "--time")
                    scene.timeLimit = std::stod(value, &used);
            }
            catch (const std::logic_error &)
            {
                used = 0;
            }
            if ((arg == "--seed" || arg == "--time") && used != value.size())
                throw SceneError(arg + " needs a number, got '" + value + "'");
            if (arg == "--seed" || arg == "--time")
                continue;
            if (arg == "--check")
                checkPath = value;
            else
                throw SceneError("unknown option " + arg + "; " + usage);
        }
        if (!(scene.timeLimit > 0.0))
            throw SceneError("the time limit must be positive");
        return checkPath.empty() ? run(scene) : check(scene, checkPath);
    }
    catch (const SceneError &e)
    {
        std::cerr << "tsrrt_planar: " << scenePath << ": " << e.what() << std::endl;
        return 2;
    }
    catch (const std::exception &e)
    {
        std::cerr << "tsrrt_planar: " << e.what() << std::endl;
        return 2;
    }
}
