// The loader between policyc's tests and the real BehaviorTree.CPP: it reads the
// <TreeNodesModel> of an XML text, registers every Action and Condition declared there as a
// node that calls back into Rust (with the node's policyc name — its registration ID, or the
// <Metadata policyc_name="…"/> of a node policyc renamed — and its input ports' values in
// declaration order), creates the tree with createTreeFromText and ticks it on request. It also
// lists BT.CPP's built-in node IDs and switches the reactive nodes' strict mode.
//
// Everything here is reached through the `extern "C"` functions at the bottom, and each of them
// catches every C++ exception and turns it into an error string: a malformed XML, an unknown
// node or a missing port gives an error to Rust, never an abort.

#include <cstdlib>
#include <cstring>
#include <exception>
#include <map>
#include <memory>
#include <sstream>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "behaviortree_cpp/bt_factory.h"
#include "tinyxml2.h"

extern "C" {

// What a Rust callback returns (see the `Code` constants in src/ffi.rs).
enum PolicycBtcppCode
{
  POLICYC_BTCPP_FALSE_OR_RUNNING = 0,
  POLICYC_BTCPP_TRUE_OR_SUCCESS = 1,
  POLICYC_BTCPP_FAILURE = 2,
  // The Rust side failed (a panic, kept there): abandon the tick.
  POLICYC_BTCPP_CALLBACK_FAILED = -1,
};

typedef int (*PolicycBtcppCallback)(void* context, const char* id, const char* const* args,
                                    size_t arg_count);

struct PolicycBtcppCallbacks
{
  void* context;
  PolicycBtcppCallback condition;
  PolicycBtcppCallback action_start;
  PolicycBtcppCallback action_running;
  PolicycBtcppCallback action_halted;
};

}  // extern "C"

namespace
{

// Raised when a Rust callback reports a failure; Rust keeps the details.
struct CallbackFailed : std::runtime_error
{
  CallbackFailed() : std::runtime_error("a Rust callback failed")
  {}
};

// One Action or Condition of the <TreeNodesModel>.
struct DeclaredNode
{
  bool is_condition = false;
  // The registration ID.
  std::string id;
  // The name the callbacks get: policyc's name (the <Metadata policyc_name="…"/> of a node
  // policyc renamed for BT.CPP), else the ID.
  std::string name;
  std::vector<std::string> ports;
};

// The port values of `node` in declaration order; a port without a value is an error.
std::vector<std::string> portValues(const BT::TreeNode& node, const std::vector<std::string>& ports)
{
  std::vector<std::string> values;
  values.reserve(ports.size());
  for(const auto& port : ports)
  {
    auto value = node.getInput<std::string>(port);
    if(!value)
    {
      throw BT::RuntimeError("node ", node.registrationName(), ": input port '", port,
                             "' has no value: ", value.error());
    }
    values.push_back(value.value());
  }
  return values;
}

// Call `callback` with the node's ID and port values.
int call(PolicycBtcppCallback callback, void* context, const std::string& id,
         const std::vector<std::string>& values)
{
  if(callback == nullptr)
  {
    throw BT::RuntimeError("node ", id,
                           " was ticked, but the tree was loaded without callbacks (load only)");
  }
  std::vector<const char*> args;
  args.reserve(values.size());
  for(const auto& value : values)
  {
    args.push_back(value.c_str());
  }
  return callback(context, id.c_str(), args.data(), args.size());
}

BT::NodeStatus actionStatus(int code, const std::string& id, const char* what)
{
  switch(code)
  {
    case POLICYC_BTCPP_FALSE_OR_RUNNING:
      return BT::NodeStatus::RUNNING;
    case POLICYC_BTCPP_TRUE_OR_SUCCESS:
      return BT::NodeStatus::SUCCESS;
    case POLICYC_BTCPP_FAILURE:
      return BT::NodeStatus::FAILURE;
    case POLICYC_BTCPP_CALLBACK_FAILED:
      throw CallbackFailed();
    default:
      throw BT::RuntimeError("action ", id, ": ", what, " returned the unknown code ",
                             std::to_string(code));
  }
}

class RustAction : public BT::StatefulActionNode
{
public:
  RustAction(const std::string& name, const BT::NodeConfig& config,
             const PolicycBtcppCallbacks* callbacks, std::shared_ptr<const DeclaredNode> declared)
    : BT::StatefulActionNode(name, config), callbacks_(callbacks), declared_(std::move(declared))
  {}

  BT::NodeStatus onStart() override
  {
    return actionStatus(invoke(callbacks_ ? callbacks_->action_start : nullptr), declared_->id,
                        "start");
  }

  BT::NodeStatus onRunning() override
  {
    return actionStatus(invoke(callbacks_ ? callbacks_->action_running : nullptr), declared_->id,
                        "running");
  }

  // Never throws: BT.CPP halts from destructors too. A failure on the Rust side is kept there.
  void onHalted() override
  {
    try
    {
      invoke(callbacks_ ? callbacks_->action_halted : nullptr);
    }
    catch(...)
    {}
  }

private:
  int invoke(PolicycBtcppCallback callback)
  {
    return call(callback, callbacks_ ? callbacks_->context : nullptr, declared_->name,
                portValues(*this, declared_->ports));
  }

  const PolicycBtcppCallbacks* callbacks_;
  std::shared_ptr<const DeclaredNode> declared_;
};

class RustCondition : public BT::ConditionNode
{
public:
  RustCondition(const std::string& name, const BT::NodeConfig& config,
                const PolicycBtcppCallbacks* callbacks,
                std::shared_ptr<const DeclaredNode> declared)
    : BT::ConditionNode(name, config), callbacks_(callbacks), declared_(std::move(declared))
  {}

  BT::NodeStatus tick() override
  {
    const int code = call(callbacks_ ? callbacks_->condition : nullptr,
                          callbacks_ ? callbacks_->context : nullptr, declared_->name,
                          portValues(*this, declared_->ports));
    switch(code)
    {
      case POLICYC_BTCPP_TRUE_OR_SUCCESS:
        return BT::NodeStatus::SUCCESS;
      case POLICYC_BTCPP_FALSE_OR_RUNNING:
        return BT::NodeStatus::FAILURE;
      case POLICYC_BTCPP_CALLBACK_FAILED:
        throw CallbackFailed();
      default:
        throw BT::RuntimeError("condition ", declared_->id, " returned the unknown code ",
                               std::to_string(code));
    }
  }

private:
  const PolicycBtcppCallbacks* callbacks_;
  std::shared_ptr<const DeclaredNode> declared_;
};

// Every Action and Condition of the text's <TreeNodesModel>, in document order.
std::vector<std::shared_ptr<const DeclaredNode>> readModel(const std::string& xml)
{
  tinyxml2::XMLDocument document;
  if(document.Parse(xml.c_str(), xml.size()) != tinyxml2::XML_SUCCESS)
  {
    throw std::runtime_error(std::string("the XML does not parse: ") + document.ErrorStr());
  }
  const tinyxml2::XMLElement* root = document.RootElement();
  if(root == nullptr || std::strcmp(root->Name(), "root") != 0)
  {
    throw std::runtime_error("the XML's root element is not <root>");
  }
  const tinyxml2::XMLElement* model = root->FirstChildElement("TreeNodesModel");
  if(model == nullptr)
  {
    throw std::runtime_error("the XML has no <TreeNodesModel>");
  }
  if(model->NextSiblingElement("TreeNodesModel") != nullptr)
  {
    throw std::runtime_error("the XML has several <TreeNodesModel> elements");
  }
  std::vector<std::shared_ptr<const DeclaredNode>> declared;
  for(auto* element = model->FirstChildElement(); element != nullptr;
      element = element->NextSiblingElement())
  {
    auto node = std::make_shared<DeclaredNode>();
    const std::string kind = element->Name();
    if(kind == "Condition")
    {
      node->is_condition = true;
    }
    else if(kind != "Action")
    {
      throw std::runtime_error("<TreeNodesModel> declares a <" + kind +
                               ">: only Action and Condition are supported");
    }
    const char* id = element->Attribute("ID");
    if(id == nullptr || *id == '\0')
    {
      throw std::runtime_error("a <" + kind + "> of <TreeNodesModel> has no ID");
    }
    node->id = id;
    node->name = id;
    for(auto* port = element->FirstChildElement(); port != nullptr;
        port = port->NextSiblingElement())
    {
      if(std::strcmp(port->Name(), "MetadataFields") == 0)
      {
        for(auto* field = port->FirstChildElement(); field != nullptr;
            field = field->NextSiblingElement())
        {
          const char* original =
              std::strcmp(field->Name(), "Metadata") == 0 ? field->Attribute("policyc_name") : nullptr;
          if(original == nullptr || *original == '\0')
          {
            throw std::runtime_error(kind + " " + node->id +
                                     ": only <Metadata policyc_name=\"…\"/> is supported in "
                                     "<MetadataFields>");
          }
          node->name = original;
        }
        continue;
      }
      if(std::strcmp(port->Name(), "input_port") != 0)
      {
        throw std::runtime_error(kind + " " + node->id + " declares a <" + port->Name() +
                                 ">: only input_port and MetadataFields are supported");
      }
      const char* name = port->Attribute("name");
      if(name == nullptr || *name == '\0')
      {
        throw std::runtime_error(kind + " " + node->id + " has an input_port without a name");
      }
      const char* type = port->Attribute("type");
      if(type != nullptr && std::strcmp(type, "std::string") != 0)
      {
        throw std::runtime_error(kind + " " + node->id + ": port '" + name + "' has type '" +
                                 type + "', not std::string");
      }
      node->ports.emplace_back(name);
    }
    declared.push_back(std::move(node));
  }
  return declared;
}

// One line per node, pre-order, indented by four spaces per level: the registration ID, then
// ` port=value` for the ports (ours in declaration order, built-in nodes' sorted by name).
void outline(const BT::TreeNode* node, int depth,
             const std::map<std::string, std::shared_ptr<const DeclaredNode>>& ours,
             std::ostringstream& out)
{
  out << std::string(size_t(depth) * 4, ' ') << node->registrationName();
  const auto& remapping = node->config().input_ports;
  auto found = ours.find(node->registrationName());
  if(found != ours.end())
  {
    for(const auto& port : found->second->ports)
    {
      auto value = remapping.find(port);
      out << ' ' << port << '=' << (value == remapping.end() ? "<missing>" : value->second);
    }
  }
  else
  {
    std::map<std::string, std::string> sorted(remapping.begin(), remapping.end());
    for(const auto& [port, value] : sorted)
    {
      out << ' ' << port << '=' << value;
    }
  }
  out << '\n';
  if(auto control = dynamic_cast<const BT::ControlNode*>(node))
  {
    for(const auto* child : control->children())
    {
      outline(child, depth + 1, ours, out);
    }
  }
  else if(auto decorator = dynamic_cast<const BT::DecoratorNode*>(node))
  {
    if(decorator->child() != nullptr)
    {
      outline(decorator->child(), depth + 1, ours, out);
    }
  }
}

char* copyString(const std::string& text)
{
  char* copy = static_cast<char*>(std::malloc(text.size() + 1));
  if(copy != nullptr)
  {
    std::memcpy(copy, text.c_str(), text.size() + 1);
  }
  return copy;
}

void setError(char** error, const std::string& text)
{
  if(error != nullptr)
  {
    *error = copyString(text.empty() ? std::string("unknown error") : text);
  }
}

}  // namespace

// A loaded tree. The factory is declared first so that it outlives the tree.
struct PolicycBtcppTree
{
  PolicycBtcppCallbacks callbacks{};
  bool has_callbacks = false;
  BT::BehaviorTreeFactory factory;
  std::map<std::string, std::shared_ptr<const DeclaredNode>> declared;
  std::unique_ptr<BT::Tree> tree;
  size_t node_count = 0;
};

extern "C" {

// Load `xml` (UTF-8, `length` bytes): register its <TreeNodesModel> with callbacks into Rust
// (`callbacks` may be null: load only, any tick is then an error) and create its main tree.
// Returns null and sets `*error` (free it with policyc_btcpp_string_free) on any failure.
PolicycBtcppTree* policyc_btcpp_load(const char* xml, size_t length,
                                     const PolicycBtcppCallbacks* callbacks, char** error)
{
  try
  {
    auto loaded = std::make_unique<PolicycBtcppTree>();
    if(callbacks != nullptr)
    {
      loaded->callbacks = *callbacks;
      loaded->has_callbacks = true;
    }
    const PolicycBtcppCallbacks* table = loaded->has_callbacks ? &loaded->callbacks : nullptr;
    const std::string text(xml, length);
    for(const auto& node : readModel(text))
    {
      BT::PortsList ports;
      for(const auto& port : node->ports)
      {
        ports.insert(BT::InputPort<std::string>(port));
      }
      BT::TreeNodeManifest manifest;
      manifest.type = node->is_condition ? BT::NodeType::CONDITION : BT::NodeType::ACTION;
      manifest.registration_ID = node->id;
      manifest.ports = ports;
      if(node->name != node->id)
      {
        manifest.metadata = { { "policyc_name", node->name } };
      }
      BT::NodeBuilder builder;
      if(node->is_condition)
      {
        builder = [table, node](const std::string& name, const BT::NodeConfig& config) {
          return std::make_unique<RustCondition>(name, config, table, node);
        };
      }
      else
      {
        builder = [table, node](const std::string& name, const BT::NodeConfig& config) {
          return std::make_unique<RustAction>(name, config, table, node);
        };
      }
      // BT.CPP refuses an ID it already has (a built-in, or one declared twice) itself.
      loaded->factory.registerBuilder(manifest, builder);
      if(!loaded->declared.emplace(node->id, node).second)
      {
        throw std::runtime_error("<TreeNodesModel> declares " + node->id + " twice");
      }
    }
    loaded->tree = std::make_unique<BT::Tree>(loaded->factory.createTreeFromText(text));
    for(const auto& subtree : loaded->tree->subtrees)
    {
      loaded->node_count += subtree->nodes.size();
    }
    return loaded.release();
  }
  catch(const std::exception& exception)
  {
    setError(error, exception.what());
  }
  catch(...)
  {
    setError(error, "a non-standard C++ exception");
  }
  return nullptr;
}

// Tick the tree exactly once (Tree::tickExactlyOnce). Returns 0 RUNNING, 1 SUCCESS,
// 2 FAILURE; -1 with `*error` set when anything threw (a Rust callback failure included).
int policyc_btcpp_tick(PolicycBtcppTree* loaded, char** error)
{
  try
  {
    switch(loaded->tree->tickExactlyOnce())
    {
      case BT::NodeStatus::RUNNING:
        return 0;
      case BT::NodeStatus::SUCCESS:
        return 1;
      case BT::NodeStatus::FAILURE:
        return 2;
      case BT::NodeStatus::IDLE:
        setError(error, "the root returned IDLE");
        return -1;
      case BT::NodeStatus::SKIPPED:
        setError(error, "the root returned SKIPPED");
        return -1;
    }
    setError(error, "the root returned an unknown status");
  }
  catch(const std::exception& exception)
  {
    setError(error, exception.what());
  }
  catch(...)
  {
    setError(error, "a non-standard C++ exception");
  }
  return -1;
}

// Halt every running node (Tree::haltTree). Returns 0, or -1 with `*error` set.
int policyc_btcpp_halt(PolicycBtcppTree* loaded, char** error)
{
  try
  {
    loaded->tree->haltTree();
    return 0;
  }
  catch(const std::exception& exception)
  {
    setError(error, exception.what());
  }
  catch(...)
  {
    setError(error, "a non-standard C++ exception");
  }
  return -1;
}

// The tree as BT.CPP built it, one node per line (see `outline`); null with `*error` on failure.
char* policyc_btcpp_outline(const PolicycBtcppTree* loaded, char** error)
{
  try
  {
    std::ostringstream out;
    if(loaded->tree->rootNode() != nullptr)
    {
      outline(loaded->tree->rootNode(), 0, loaded->declared, out);
    }
    return copyString(out.str());
  }
  catch(const std::exception& exception)
  {
    setError(error, exception.what());
  }
  catch(...)
  {
    setError(error, "a non-standard C++ exception");
  }
  return nullptr;
}

// Nodes of every subtree of the tree, as BT.CPP counts them.
size_t policyc_btcpp_node_count(const PolicycBtcppTree* loaded)
{
  return loaded->node_count;
}

// Destroy a loaded tree. The tree is halted first (running actions get their halt callback);
// nothing thrown here reaches the caller.
void policyc_btcpp_free(PolicycBtcppTree* loaded)
{
  if(loaded == nullptr)
  {
    return;
  }
  try
  {
    loaded->tree->haltTree();
  }
  catch(...)
  {}
  try
  {
    delete loaded;
  }
  catch(...)
  {}
}

// The IDs BT.CPP's factory registers itself (BehaviorTreeFactory::builtinNodes), sorted, one
// per line; null with `*error` on failure.
char* policyc_btcpp_builtin_ids(char** error)
{
  try
  {
    const BT::BehaviorTreeFactory factory;
    std::ostringstream out;
    for(const auto& id : factory.builtinNodes())
    {
      out << id << '\n';
    }
    return copyString(out.str());
  }
  catch(const std::exception& exception)
  {
    setError(error, exception.what());
  }
  catch(...)
  {
    setError(error, "a non-standard C++ exception");
  }
  return nullptr;
}

// ReactiveSequence::EnableException and ReactiveFallback::EnableException: whether a reactive
// node throws when a child other than the one running returns RUNNING. Process-wide (static
// in BT.CPP); off by default.
void policyc_btcpp_set_reactive_exceptions(int enable)
{
  BT::ReactiveSequence::EnableException(enable != 0);
  BT::ReactiveFallback::EnableException(enable != 0);
}

void policyc_btcpp_string_free(char* text)
{
  std::free(text);
}

}  // extern "C"
