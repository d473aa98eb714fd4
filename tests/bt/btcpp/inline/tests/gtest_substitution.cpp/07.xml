  <root BTCPP_format="4">
    <BehaviorTree ID="Child">
      <AlwaysSuccess />
    </BehaviorTree>
  </root>
  
