<root BTCPP_format="4">
  <BehaviorTree ID="MainTree">
    <CountAction/>
  </BehaviorTree>
</root>
